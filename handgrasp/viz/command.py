"""``handgrasp view FILE``: a grasp file drawn with Meshcat, as offline HTML or live.

Registered by :data:`handgrasp.cli.COMMAND_MODULES`; the top level imports only the standard
library (``handgrasp --help`` stays fast, and works without Meshcat).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

EXIT_INPUT = 2


def register(subparsers: Any) -> None:
    from ..solvers import BACKENDS

    p = subparsers.add_parser(
        "view",
        help="draw a grasp file with Meshcat: hand, object, friction cones, contact forces",
        description=(
            "Draw a grasp file (plain or hand grasp) with Meshcat: the hand at its posture, the object, one "
            "friction cone per contact (on the finger's side, half-angle atan(mu)), the optimal contact forces "
            "(or the internal force of the force-closure margin) coloured by how close they are to their cone, "
            "and the object wrench; for a robot stance, the robot's meshes and the ground. Without --html, "
            "serves the view live (as with --serve)."
        ),
    )
    p.add_argument("file", help="grasp file (.json, .yaml): plain contacts, a hand grasp or a robot stance")
    p.add_argument("--html", metavar="OUT.html", help="write the view as one offline HTML page")
    p.add_argument("--serve", action="store_true", help="serve the view live on localhost until Ctrl-C")
    p.add_argument("--open", action="store_true", help="with --serve, open the page in a web browser")
    p.add_argument("--solver", default="native", choices=list(BACKENDS))
    p.add_argument("--force-scale", type=float, metavar="M_PER_N", help="arrow length per newton [m/N]")
    p.add_argument(
        "--view-from", type=float, nargs=3, metavar=("X", "Y", "Z"), help="direction from the grasp to the camera"
    )
    p.set_defaults(handler=run)


def _check_writable(path: str) -> str | None:
    """None when ``path`` can be written, else why not."""
    target = Path(path)
    if target.is_dir():
        return "is a directory"
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        return f"folder {parent} does not exist"
    if target.exists() and not os.access(target, os.W_OK):
        return "permission denied"
    if not target.exists() and not os.access(parent, os.W_OK):
        return f"permission denied in {parent}"
    return None


def view_file(
    path: str | os.PathLike[str],
    solver: str = "native",
    force_scale: float | None = None,
    view_from: Any = None,
) -> Any:
    """A :class:`~handgrasp.viz.meshcat_view.GraspView` of a grasp file, analyzed with
    ``solver``. A hand grasp whose contacts cannot be set up (a fingertip off the object, failed
    contact IK) or a grasp the solver cannot answer is still drawn, the failure in the title.
    Files that cannot be read, and bad hands, objects or contact lists, raise as in
    ``handgrasp analyze``."""
    from ..core.analyze import analyze
    from ..core.exceptions import HandgraspError, InvalidInputError
    from ..files.grasp_file import load_grasp_file, read_document
    from .meshcat_view import view_grasp

    path = Path(path)
    document = read_document(path)
    if "robot" in document:  # a stance: the robot's meshes, the ground
        from .stance_view import view_stance_file

        return view_stance_file(path, solver, force_scale, view_from)
    hand = obj = None
    error = None
    if "hand" in document:
        from ..files.hand_document import hand_from_document, spec_from_hand_document
        from ..hand.objects import object_from_dict

        try:
            spec = load_grasp_file(path)
        except InvalidInputError as err:
            # draw the hand where it is, contacts at the fingertips' nearest object points
            relaxed = {**document, "ik": False, "contact_tolerance": 1e6}
            try:
                spec = spec_from_hand_document(relaxed, path.parent)
            except HandgraspError:
                raise err from None
            error = str(err)
        hand = hand_from_document(document["hand"], path.parent)
        obj = object_from_dict(document["object"], path.parent)
    else:
        spec = load_grasp_file(path)
    analysis = None
    if error is None:
        try:
            analysis = analyze(spec, solver)
        except HandgraspError as err:
            error = f"the {solver} solver failed: {err}"
        else:
            if not analysis.answered:
                error = "not answered"
    return view_grasp(
        spec,
        analysis,
        hand=hand,
        obj=obj,
        force_scale=force_scale,
        view_from=view_from,
        title=path.name,
        error=error,
    )


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def wait_for_interrupt() -> None:
    """Sleep until Ctrl-C or SIGTERM; either way, return normally (so that Meshcat's server,
    a child process, is stopped by its exit handler)."""
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)
    finally:
        signal.signal(signal.SIGTERM, previous)


def run(args: argparse.Namespace) -> int:
    if args.html is not None:
        why = _check_writable(args.html)
        if why is not None:
            print(f"handgrasp: error: --html {args.html}: cannot write: {why}", file=sys.stderr)
            return EXIT_INPUT
    if args.force_scale is not None and not args.force_scale > 0:
        print(f"handgrasp: error: --force-scale must be > 0 [m/N], got {args.force_scale}", file=sys.stderr)
        return EXIT_INPUT
    try:
        view = view_file(args.file, args.solver, args.force_scale, args.view_from)
    except ValueError as err:
        from ..core.exceptions import HandgraspError

        if isinstance(err, HandgraspError):
            raise
        print(f"handgrasp: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    if view.scene.failed:
        print(f"handgrasp: warning: {view.scene.title}", file=sys.stderr)
    if args.html is not None:
        try:
            view.save_html(args.html)
        except OSError as err:
            print(f"handgrasp: error: --html {args.html}: cannot write: {err.strerror or err}", file=sys.stderr)
            return EXIT_INPUT
        print(f"wrote {args.html}: {view.scene.title}")
    if args.serve or args.html is None:
        url = view.serve(open_browser=args.open)
        print(view.scene.title)
        for line in view.scene.legend:
            print(f"  {line}")
        print(f"Meshcat view at {url} (Ctrl-C to stop)", flush=True)
        wait_for_interrupt()
    return 0
