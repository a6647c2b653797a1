"""``handgrasp simulate FILE``: a hand grasp document simulated in MuJoCo under the joint
torques of its optimal contact forces (or of a force given), and whether the object stays.

Registered by :data:`handgrasp.cli.COMMAND_MODULES`; the top level imports only the standard
library (``handgrasp --help`` stays fast, and works without MuJoCo).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

EXIT_INPUT = 2


def register(subparsers: Any) -> None:
    from ..solvers import BACKENDS

    p = subparsers.add_parser(
        "simulate",
        help="simulate a hand grasp in MuJoCo under the torques of its optimal forces: does the object stay?",
        description=(
            "Build a MuJoCo scene from a hand grasp document (the hand's URDF, fingertip spheres, the object as a "
            "free body with its mass, one contact per grasp contact with its model and friction, elliptic cones), "
            "command the joint torques J^T x + g(q) of the optimal contact forces x (or of --force), simulate, and "
            "report whether the object stays within the tolerance, its drift, and the contact forces MuJoCo finds "
            "next to handgrasp's. Needs the sim extra (pip install 'handgrasp[sim]')."
        ),
    )
    p.add_argument("file", help="hand grasp document (.json, .yaml)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="simulated time [s] (default 2)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--html", metavar="OUT.html", help="write a Meshcat animation of the motion (needs the viz extra)")
    p.add_argument(
        "--force",
        type=float,
        nargs="+",
        metavar="X",
        help="the contact wrench x to command (m numbers, handgrasp's contact frames) instead of the optimal one",
    )
    p.add_argument(
        "--stiffness",
        type=float,
        default=0.0,
        metavar="K",
        help="pull of each joint back to the grasp posture [N m/rad] on top of the torques (default 0: pure "
        "torque control)",
    )
    p.add_argument("--damping", type=float, default=None, metavar="D", help="joint damping [N m s/rad] (default 0.05)")
    p.add_argument(
        "--armature", type=float, default=0.0, metavar="I", help="rotor inertia at every joint [kg m^2] (default 0)"
    )
    p.add_argument(
        "--timestep", type=float, default=None, metavar="S", help="simulation time step [s] (default 0.0005)"
    )
    p.add_argument(
        "--disturbance",
        type=float,
        nargs=6,
        metavar=("FX", "FY", "FZ", "MX", "MY", "MZ"),
        help="a constant wrench on the object [N, N m] (about its reference point, base frame)",
    )
    p.add_argument("--tolerance", type=float, default=None, metavar="M", help="drift still held [m] (default 0.002)")
    p.add_argument("--links", action="store_true", help="let the other links' collision primitives touch the object")
    p.add_argument("--solver", default="auto", choices=list(BACKENDS), help="solver of the optimal forces")
    p.set_defaults(handler=run)


def simulate_file(
    path: str | os.PathLike[str],
    duration: float | None = None,
    *,
    force: Sequence[float] | None = None,
    options: Any = None,
    disturbance: Sequence[float] | None = None,
    tolerance: float | None = None,
    solver: str = "auto",
) -> tuple[Any, Any]:
    """The hand grasp of a document and its :class:`~handgrasp.sim.result.SimulationResult`:
    the torques of ``force`` (None: the optimal contact forces of ``handgrasp analyze``)."""
    from ..core.analyze import analyze
    from ..core.exceptions import InvalidInputError
    from ..files.grasp_file import read_document
    from ..files.hand_document import hand_grasp_from_document
    from .simulate import DEFAULT_DURATION, DEFAULT_TOLERANCE, simulate_grasp

    for name, value in (("duration", duration), ("tolerance", tolerance)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise InvalidInputError(name, value, "must be a finite number > 0")  # before the analysis
    path = Path(path)
    document = read_document(path)
    if "hand" not in document:
        raise InvalidInputError("hand", None, "simulate needs a hand grasp document (a hand, a posture, an object)")
    grasp = hand_grasp_from_document(document, path.parent)
    if force is None:
        analysis = analyze(grasp.to_spec(), solver)
        opt = analysis.optimization
        if opt is None or opt.force is None:
            ex = analysis.existence
            why = "the document has no task wrench" if ex is None else f"force existence: {ex.status}"
            raise InvalidInputError("force", None, f"no optimal contact forces to command ({why}); give --force")
        force = opt.force
    result = simulate_grasp(
        grasp,
        force,
        DEFAULT_DURATION if duration is None else duration,
        options=options,
        disturbance=disturbance,
        tolerance=DEFAULT_TOLERANCE if tolerance is None else tolerance,
    )
    return grasp, result


def run(args: argparse.Namespace) -> int:
    from ..files.outputs import check_output_file

    try:
        from .scene import DEFAULT_DAMPING, SceneOptions
    except ModuleNotFoundError as err:
        if err.name != "mujoco":
            raise
        print(f"handgrasp: error: {err}", file=sys.stderr)
        return EXIT_INPUT

    if args.html is not None:
        check_output_file(args.html, "--html")
    options = SceneOptions(
        stiffness=args.stiffness,
        damping=DEFAULT_DAMPING if args.damping is None else args.damping,
        armature=args.armature,
        links=args.links,
        **({} if args.timestep is None else {"timestep": args.timestep}),
    )
    grasp, result = simulate_file(
        args.file,
        args.duration,
        force=args.force,
        options=options,
        disturbance=args.disturbance,
        tolerance=args.tolerance,
        solver=args.solver,
    )
    if args.html is not None:
        from .animation import animate_simulation

        animate_simulation(grasp, result, title=Path(args.file).name, html=args.html)
    if args.json:
        out = {"file": str(args.file), "stiffness": args.stiffness, "simulation": result.to_json()}
        if args.html is not None:
            out["html"] = str(args.html)
        print(json.dumps(out))
        return 0
    from .result import ACCELERATING, format_simulation

    print(format_simulation(result, Path(args.file).name))
    if not result.holds and args.stiffness == 0 and result.growth == ACCELERATING:
        print(
            "  note          : the drift grows ever faster: under pure torque control the motion about this "
            "equilibrium grows; try --stiffness 1, or more damping (--damping 3) (docs/simulation.md)"
        )
    if args.html is not None:
        print(f"wrote {args.html}")
    return 0
