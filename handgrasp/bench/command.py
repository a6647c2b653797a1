"""``handgrasp bench``: time the native solver against cvxpy, Clarabel and ProxSuite.

    handgrasp bench [--quick] [--json] [--out DIR | --update-results] [--anchor-cache DIR | --no-anchor]

Results go to ``out/bench/`` under the current folder unless ``--out DIR`` is given;
``--update-results`` regenerates the committed ``analysis/results/bench.*`` of a checkout. The
folder is checked before the run (exit 2 when it cannot be written).

Only the standard library is imported here: the work is in ``handgrasp.bench.runner``.
"""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``bench`` subcommand."""
    b = subparsers.add_parser(
        "bench",
        help="time the native solver side by side with cvxpy + Clarabel and ProxSuite",
        description=(
            "MAXDET, force closure and existence margins on seeded random grasps of 2-20 contacts, "
            "every contact model, with and without a force box; writes bench.md, bench.json and "
            "bench.png into out/bench/ of the current folder (--out DIR elsewhere; --update-results: "
            "the committed analysis/results/ of a checkout)."
        ),
    )
    b.add_argument(
        "--quick",
        action="store_true",
        help="a short run (under 2 minutes once the generated anchor code is cached; its first build adds a minute)",
    )
    b.add_argument("--json", action="store_true", help="print the results as one JSON object")
    b.add_argument(
        "--out", metavar="DIR", default=None, help="folder for bench.md, bench.json, bench.png (default out/bench)"
    )
    b.add_argument(
        "--update-results",
        action="store_true",
        help="write into analysis/results of the source checkout (the results the README cites)",
    )
    b.add_argument(
        "--anchor-cache",
        metavar="DIR",
        default=None,
        help="root of the CVXPYgen code cache of the anchor rows (default $HANDGRASP_CVXPYGEN_CACHE "
        "or ~/.cache/handgrasp/cvxpygen)",
    )
    b.add_argument(
        "--no-anchor", action="store_true", help="leave out the generated-code anchor rows (CVXPYgen, QOCO, ECOS)"
    )
    b.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    from .runner import main

    return main(
        quick=args.quick,
        as_json=args.json,
        out=args.out,
        update_results=args.update_results,
        anchor_cache=args.anchor_cache,
        anchor=not args.no_anchor,
    )
