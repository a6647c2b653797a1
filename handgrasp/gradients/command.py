"""``handgrasp improve FILE --objective ... --out OUT [--html OUT.html]``: a better posture of a
hand grasp document (:func:`~handgrasp.gradients.improve.improve_grasp`), written as a document.

Registered by :data:`handgrasp.cli.COMMAND_MODULES`; the top level imports only the standard
library (``handgrasp --help`` stays fast).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

EXIT_INPUT = 2
OBJECTIVE_NAMES = ("force_closure_margin", "payload", "objective")


def register(subparsers: Any) -> None:
    from ..solvers import BACKENDS

    p = subparsers.add_parser(
        "improve",
        help="climb an answer of a hand grasp over the postures that keep its contacts",
        description=(
            "From the document's posture (after its contact IK), climb the chosen answer along its derivative "
            "per joint, projected on the postures that keep the fingertips on the object (contact IK after each "
            "step), within the joint limits, the other links kept the collision margin off the object and no "
            "new overlap of links. Writes the document at the better posture (same keys, ik: false) and prints "
            "the answer before and after with the number of evaluations. objective: force_closure_margin and "
            "payload are raised, objective (MAXDET's w.x - ln det P) is lowered."
        ),
    )
    p.add_argument("file", help="hand grasp document (.yaml, .json)")
    p.add_argument("--objective", default="force_closure_margin", choices=OBJECTIVE_NAMES)
    p.add_argument("--out", required=True, metavar="OUT", help="the improved document (.yaml/.yml: YAML, else JSON)")
    p.add_argument(
        "--html", metavar="OUT.html", help="also write a Meshcat page of the climb: the grasp before, on the way, after"
    )
    p.add_argument("--solver", default="auto", choices=list(BACKENDS))
    p.add_argument("--max-iterations", type=int, default=200, metavar="N", help="steps at most (default 200)")
    p.add_argument(
        "--max-evaluations",
        type=int,
        metavar="N",
        help="evaluations at most (trial postures and derivatives; default: no limit)",
    )
    p.add_argument(
        "--collision-margin",
        type=float,
        metavar="M",
        help="clearance [m] the other links keep from the object (default: the document's ik collision_margin, "
        "else 0.001; a negative value: not looked at)",
    )
    p.set_defaults(handler=run)


def _margin(args: argparse.Namespace, ik: dict | None) -> float | None:
    from ..hand.contact_ik import RECOMMENDED_COLLISION_MARGIN

    if args.collision_margin is not None:
        return None if args.collision_margin < 0 else float(args.collision_margin)
    if ik is not None:
        return ik.get("collision_margin")
    return RECOMMENDED_COLLISION_MARGIN


def run(args: argparse.Namespace) -> int:
    from ..viz.command import _check_writable

    for flag, path in (("--out", args.out), ("--html", args.html)):
        if path is not None:
            why = _check_writable(path)
            if why is not None:
                print(f"handgrasp: error: {flag} {path}: cannot write: {why}", file=sys.stderr)
                return EXIT_INPUT
    for flag, value in (("--max-iterations", args.max_iterations), ("--max-evaluations", args.max_evaluations)):
        if value is not None and value < 0:
            print(f"handgrasp: error: {flag} must be >= 0, got {value}", file=sys.stderr)
            return EXIT_INPUT
    from ..files.hand_document import document_at_posture, load_hand_grasp, rebase_paths, write_document
    from .improve import improve_grasp

    read = load_hand_grasp(args.file)
    result = improve_grasp(
        read.grasp,
        read.at,
        args.objective,
        solver=args.solver,
        collision_margin=_margin(args, read.ik),
        max_iterations=args.max_iterations,
        max_evaluations=args.max_evaluations,
    )
    source, out = Path(args.file), Path(args.out)
    document = rebase_paths(read.document, source.parent, out.parent if str(out.parent) else Path("."))
    write_document(document_at_posture(document, result.final.posture.as_dict()), out)
    word = "lowered" if args.objective == "objective" else "raised"
    print(f"{args.file}: {args.objective}")
    print(f"  before : {result.before:.10g}")
    print(f"  after  : {result.after:.10g}  ({word} by {result.gain:+.2%})")
    print(f"  {result.iterations} steps, {result.evaluations} evaluations; stopped: {result.stop}")
    print(f"wrote {out}")
    if args.html is not None:
        _write_html(result, args.objective, args.html, read.object, read.at)
        print(f"wrote {args.html}")
    return 0


#: Postures of the climb shown by ``--html`` between the first and the last.
HTML_FRAMES = 8


def _write_html(result: Any, objective: str, path: str, obj: Any, at: Any) -> None:
    """The climb as a Meshcat animation: the start, up to :data:`HTML_FRAMES` kept steps, the end."""
    import numpy as np

    from ..core.solve import check_force_closure, optimize_forces
    from ..viz.meshcat_view import animate_postures

    steps = list(result.history[:-1])
    if len(steps) > HTML_FRAMES:
        steps = [steps[int(i)] for i in np.linspace(0, len(steps) - 1, HTML_FRAMES).round()]
    grasps = [result.initial] + [at(s.values) for s in steps] + [result.final]
    forces = []
    for g in grasps:
        if objective == "force_closure_margin" or g.wrench is None:
            forces.append(check_force_closure(g.grasp))
        else:
            forces.append(optimize_forces(g.grasp, g.wrench, g.bounds, g.weights))
    animate_postures(
        result.initial.posture.hand,
        [g.posture for g in grasps],
        forces,
        grasps=grasps,
        obj=obj,
        fps=1.0 if len(grasps) > 2 else 0.5,
        title=f"{objective}: {result.before:.6g} (before) -> {result.after:.6g} (after), {len(grasps)} postures",
        html=path,
        repetitions=1000,
    )
