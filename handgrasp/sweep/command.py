"""``handgrasp sweep`` and ``handgrasp plot``: posture sweep studies from the command line.

    handgrasp sweep SPEC --out DIR [--csv] [--workers N] [--engine local|serial|dask]
                    [--scheduler tcp://HOST:PORT] [--chunk-size K] [--overwrite] [--no-progress]
    handgrasp plot DIR --x PARAM [--y PARAM] --value COLUMN [--out FILE] [--where COL=VALUE ...]
                   [--by PARAM] [--agg mean|min|max|median] [--bins N]

Only the standard library is imported here: the work is imported by the handlers.
"""

from __future__ import annotations

import argparse
import sys


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` and ``plot`` subcommands."""
    s = subparsers.add_parser(
        "sweep",
        help="run a sweep study: a hand grasp or stance document over a grid or random samples of parameters",
        description=(
            "Run the analyses of a sweep spec (see handgrasp/sweep/spec.py) for every sample, chunk by chunk, "
            "into DIR: one Parquet file per chunk and DIR/results.parquet at the end. Run the same command "
            "again to resume a sweep that was stopped: only the missing chunks are computed."
        ),
    )
    s.add_argument("file", metavar="SPEC", help="sweep spec (.yaml or .json)")
    s.add_argument(
        "--out", required=True, metavar="DIR", help="results folder (created; resumed when it holds this sweep)"
    )
    s.add_argument("--csv", action="store_true", help="also write DIR/results.csv")
    s.add_argument("--workers", type=_positive, default=None, metavar="N", help="worker processes (default: all cores)")
    s.add_argument(
        "--engine",
        choices=("local", "serial", "dask"),
        default="local",
        help="local: a process pool on this machine (default); serial: this process; dask: a Dask cluster",
    )
    s.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="Dask scheduler (default: start a LocalCluster)")
    s.add_argument(
        "--chunk-size", type=_positive, default=None, metavar="K", help="samples per chunk (overrides the spec's)"
    )
    s.add_argument("--overwrite", action="store_true", help="discard the results already in DIR")
    s.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    s.set_defaults(handler=_sweep)

    p = subparsers.add_parser(
        "plot",
        help="plot a sweep's results: a heatmap over two parameters or lines over one",
        description=(
            "A heatmap of COLUMN over the parameters --x and --y, or a line plot over --x (one line per value "
            "of --by). Rows are chosen with --where; the other parameters are aggregated with --agg. "
            "Boolean columns (e.g. force_closure.answer) are plotted as 0/1."
        ),
    )
    p.add_argument("dir", metavar="DIR", help="a sweep's results folder (or a results .parquet file)")
    p.add_argument(
        "--x", required=True, metavar="PARAM", help="column on the horizontal axis (e.g. 'object.position[0]')"
    )
    p.add_argument("--y", metavar="PARAM", help="column on the vertical axis: a heatmap")
    p.add_argument("--value", required=True, metavar="COLUMN", help="what to plot (e.g. force_closure.margin)")
    p.add_argument("--by", metavar="PARAM", help="line plots: one line per value of this column")
    p.add_argument("--where", action="append", default=[], metavar="COL=VALUE", help="keep rows with COL == VALUE")
    p.add_argument("--agg", choices=("mean", "min", "max", "median"), default="mean", help="over the other parameters")
    p.add_argument(
        "--bins", type=_positive, metavar="N", help="group numeric --x/--y values into N bins (random samples)"
    )
    p.add_argument("--title", help="figure title")
    p.add_argument(
        "--out", metavar="FILE", help="PNG file (default: DIR/plot-<value>-<x>[-<y>].png; a missing folder is created)"
    )
    p.set_defaults(handler=_plot)


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _sweep(args: argparse.Namespace) -> int:
    from .stances import is_stance_sweep

    if is_stance_sweep(args.file):  # a stance document as the base: the robot's questions per sample
        from .stances import run_stance_sweep

        path = run_stance_sweep(args.file, args.out, csv=args.csv, progress=args.progress)
        print(f"wrote {path}")
        return 0
    from .driver import run_sweep

    report = run_sweep(
        args.file,
        args.out,
        csv=args.csv,
        workers=args.workers,
        engine=args.engine,
        scheduler=args.scheduler,
        chunk_size=args.chunk_size,
        progress=args.progress,
        overwrite=args.overwrite,
    )
    print(report.summary())
    return 0


def _plot(args: argparse.Namespace) -> int:
    from .plots import plot_sweep_report

    report = plot_sweep_report(
        args.dir,
        x=args.x,
        y=args.y,
        value=args.value,
        out=args.out,
        where=args.where,
        by=args.by,
        agg=args.agg,
        title=args.title,
        bins=args.bins,
    )
    for folder in report.created:
        print(f"created folder {folder} (for --out)", file=sys.stderr)
    print(report.path)
    print(report.summary)
    return 0


if __name__ == "__main__":  # pragma: no cover
    from ..cli import main

    sys.exit(main(["sweep", *sys.argv[1:]]))
