"""The ``handgrasp`` command line: analyze, demo (and more as the project grows).

Exit status: 0 answered; 1 internal error; 2 bad input (one line on stderr naming the field); 3 a solver
could not give an answer that was asked for.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from importlib import import_module
from pathlib import Path

from .core.exceptions import GraspFileError, HandgraspError, InvalidInputError

#: Modules that add subcommands: each has ``register(subparsers)``, which adds its parsers and
#: sets ``handler=`` (a function of the parsed arguments returning the exit status). Their
#: top level imports only the standard library, so that ``handgrasp --help`` stays fast.
COMMAND_MODULES = (
    "handgrasp.viz.command",
    "handgrasp.sweep.command",
    "handgrasp.bench.command",
    "handgrasp.gradients.command",
    "handgrasp.sim.command",
)

EXIT_INTERNAL = 1
EXIT_INPUT = 2
EXIT_UNANSWERED = 3


def _parser() -> argparse.ArgumentParser:
    from .solvers import BACKENDS  # the registry names the solvers (handgrasp is imported already)

    parser = argparse.ArgumentParser(
        prog="handgrasp",
        description="Exact grasp analysis of multi-fingered hands (friction cones as LMIs).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    a = sub.add_parser("analyze", help="force closure, existence and optimal forces of a grasp file")
    a.add_argument("file", help="grasp file (.json, .yaml): plain contacts, a hand grasp or a robot stance")
    a.add_argument("--json", action="store_true", help="print one JSON object (docs/json_output.md)")
    a.add_argument("--solver", default="auto", choices=list(BACKENDS))
    a.add_argument("--matrices", action="store_true", help="add G, J, g and the contacts to --json")
    a.add_argument(
        "--gradients",
        action="store_true",
        help="hand grasps: the answers' derivatives per joint [per rad] (docs/gradients.md)",
    )
    d = sub.add_parser("demo", help="analyze the paper's example grasps and print the results")
    d.add_argument("--solver", default="auto", choices=list(BACKENDS))
    for module_name in COMMAND_MODULES:
        try:
            module = import_module(module_name)
        except ModuleNotFoundError as err:
            if err.name is None or not module_name.startswith(err.name):  # a failing import inside it
                raise
            continue
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if getattr(args, "handler", None) is not None:
            return int(args.handler(args))
        if args.command == "analyze":
            return _analyze(args)
        if args.command == "demo":
            return _demo(args)
    except (InvalidInputError, GraspFileError) as err:
        where = getattr(args, "file", "")
        prefix = f"{where}: " if where and not str(err).startswith(str(where)) else ""
        print(f"handgrasp: error: {prefix}{_one_line(err)}", file=sys.stderr)
        return EXIT_INPUT
    except HandgraspError as err:
        print(f"handgrasp: error: {_one_line(err)}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:  # e.g. piped into `head`: not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("handgrasp: interrupted", file=sys.stderr)
        return 130
    except Exception as err:  # a bug of ours: one line, the traceback only on request
        if os.environ.get("HANDGRASP_DEBUG"):
            raise
        print(
            f"handgrasp: internal error: {type(err).__name__}: {_one_line(err)} "
            "(set HANDGRASP_DEBUG=1 for the traceback, and please report it)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL
    return 0


def _one_line(err: BaseException) -> str:
    """The message on one line (YAML and URDF parsers write several)."""
    return " ".join(str(err).split())


def _analyze(args: argparse.Namespace) -> int:
    from .core.analyze import analyze, format_table
    from .files.grasp_file import load_grasp_file, read_document

    if "robot" in read_document(args.file):  # a stance: the robot's own questions too
        return _analyze_stance(args)
    gradients = None
    if args.gradients:
        import dataclasses

        from .files.hand_document import load_hand_grasp
        from .gradients import posture_gradients

        read = load_hand_grasp(args.file)
        hand_grasp = read.grasp
        description = str(read.document.get("description", ""))
        spec = dataclasses.replace(hand_grasp.to_spec(), source=str(args.file), description=description)
        gradients = posture_gradients(hand_grasp, args.solver)
    else:
        spec = load_grasp_file(args.file)
    result = analyze(spec, args.solver, payload=True)  # hand grasps: the payload along gravity too
    if args.json:
        out = result.to_json(matrices=args.matrices)
        if gradients is not None:
            out["gradients"] = gradients.to_json()
        print(json.dumps(out))
    else:
        print(format_table(result))
        if gradients is not None:
            from .gradients.answers import format_gradients

            print(format_gradients(gradients))
    return 0 if result.answered else EXIT_UNANSWERED


def _analyze_stance(args: argparse.Namespace) -> int:
    from .files.stance_document import load_stance_file
    from .robot.answers import analyze_stance

    stance, document = load_stance_file(args.file)
    result = analyze_stance(
        stance, args.solver, source=str(args.file), friction=bool(document.get("least_friction", True)),
        description=str(document.get("description", "")),
    )
    if args.json:
        print(json.dumps(result.to_json(matrices=args.matrices)))
    else:
        print(result.table())
    return 0 if result.answered else EXIT_UNANSWERED


def _demo(args: argparse.Namespace) -> int:
    from .core.analyze import analyze, format_table
    from .files.grasp_file import load_grasp_file

    folder = _examples_folder()
    files = sorted(folder.glob("*.json"))
    if not files:
        print(f"handgrasp: error: no example grasps found in {folder}", file=sys.stderr)
        return EXIT_INPUT
    status = 0
    for path in files:
        result = analyze(load_grasp_file(path), args.solver)
        print(format_table(result))
        print()
        if not result.answered:
            status = EXIT_UNANSWERED
    return status


def _examples_folder() -> Path:
    """The example grasps: ``examples/grasps`` of a source checkout, else the packaged copy
    (``handgrasp/data/grasps``, kept identical by a test)."""
    from .files.examples import EXAMPLE_GRASPS

    checkout = Path(__file__).resolve().parent.parent / "examples" / "grasps"
    return checkout if checkout.is_dir() else EXAMPLE_GRASPS


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
