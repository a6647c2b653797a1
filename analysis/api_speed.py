"""What the public functions cost, beside the generated-code anchor, on the four-finger box grasp.

Problem: issue 11 asks for every question in microseconds through the public API, ahead of C
code generated for the same convex program. This script times what users call, on the packaged
``four_finger_box`` grasp (4 pcwf contacts, mu 0.5, force box [-10, 10]), in one process:

1. the one-call functions on a prebuilt ``Grasp`` (closure, existence, MAXDET, capacity);
2. building the grasp (``Grasp.from_arrays``, ``Grasp(contacts)``);
3. a new grasp every call, built from arrays and then asked (a control loop);
4. the batch methods on 1,000 new grasps, and ``GraspLoop``'s four questions on ``(1000, 4, 3)``
   arrays;
5. the anchor: CVXPYgen's QOCO code for the force-closure margin, a new ``G`` each call (only with
   the ``anchor`` extra; its first build takes about a minute and is cached).

Medians of ``--calls`` calls [us] and their ratio to the QOCO code measured in the same run. The
machines are shared: compare ratios of one run, not times across runs.

Run: ``python analysis/api_speed.py [--calls N] [--out DIR | --update-results]``; writes
``api_speed.md`` and ``api_speed.json`` into ``out/api_speed/`` of the current folder, or DIR.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from handgrasp import (  # noqa: E402
    CapacityProblem,
    ExistenceProblem,
    ForceClosureProblem,
    Grasp,
    GraspLoop,
    OptimizationProblem,
    check_existence,
    check_force_closure,
    get_solver,
    optimize_forces,
    wrench_capacity,
)
from handgrasp.bench.runner import _grasps_of, perturbed_geometry  # noqa: E402
from handgrasp.files.examples import example_grasp_path  # noqa: E402
from handgrasp.files.grasp_file import load_grasp_file  # noqa: E402
from handgrasp.files.outputs import add_output_arguments, parsed_output_folder, shown  # noqa: E402

#: Grasps of the batch rows.
BATCH = 1000


def median_us(fn, calls: int) -> float:
    """Median time of ``fn()`` over ``calls`` calls after one warm-up call [us]."""
    fn()
    times = []
    for _ in range(calls):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times) * 1e6)


def measure(calls: int, say=print) -> dict[str, float | None]:
    spec = load_grasp_file(example_grasp_path("four_finger_box"))
    g, F, B = spec.grasp, np.asarray(spec.wrench, dtype=float), spec.bounds
    d = np.array([0, 0, -1.0, 0, 0, 0])
    geometry = perturbed_geometry(g, 4 * calls + 8)
    rows: dict[str, float | None] = {"QOCO generated force closure, a new G each call": None}
    try:
        from handgrasp.bench import anchor

        if anchor.anchor_unavailable() is None:
            A, b, _ = B.inequalities(g.m)
            generated = anchor.generated_solver(g, "force_closure", "QOCO", A=A, say=lambda s: None)
            generated.bind(g, None, b)
            fresh = iter(_grasps_of(g, geometry))
            rows["QOCO generated force closure, a new G each call"] = median_us(
                lambda: generated.solve(next(fresh)), calls
            )
    except ImportError:
        pass
    say(
        "anchor measured"
        if rows["QOCO generated force closure, a new G each call"]
        else "no anchor (pip install -e '.[anchor]')"
    )
    rows["check_force_closure, prebuilt grasp"] = median_us(lambda: check_force_closure(g), calls)
    rows["check_existence (box), prebuilt grasp"] = median_us(lambda: check_existence(g, F, B), calls)
    rows["optimize_forces (box), prebuilt grasp"] = median_us(lambda: optimize_forces(g, F, B), calls)
    rows["wrench_capacity (box), prebuilt grasp"] = median_us(lambda: wrench_capacity(g, d, B), calls)
    models, mu = [c.model for c in g.contacts], [c.mu for c in g.contacts]
    P, N = geometry[0]
    rows["Grasp.from_arrays, 4 contacts"] = median_us(lambda: Grasp.from_arrays(P, N, models, mu), calls)
    rows["Grasp(contacts), prebuilt contacts"] = median_us(lambda: Grasp(g.contacts), calls)
    say("single questions measured")
    for name, ask in (
        ("force closure", lambda G: check_force_closure(G)),
        ("existence", lambda G: check_existence(G, F, B)),
        ("MAXDET", lambda G: optimize_forces(G, F, B)),
        ("capacity", lambda G: wrench_capacity(G, d, B)),
    ):
        moved = iter(geometry)
        rows[f"new grasp from arrays + {name}"] = median_us(
            lambda: ask(Grasp.from_arrays(*next(moved), models, mu)), calls
        )
    say("new grasps measured")
    solver = get_solver("auto")
    batches = (
        ("force closure", lambda G: ForceClosureProblem(G), solver.force_closure_batch),
        ("existence", lambda G: ExistenceProblem(G, B, F), solver.existence_batch),
        ("MAXDET", lambda G: OptimizationProblem(G, B, F), solver.optimization_batch),
        ("capacity", lambda G: CapacityProblem(G, B, d, np.zeros(6)), solver.capacity_batch),
    )
    for name, make, run in batches:
        run([make(G) for G in _grasps_of(g, geometry[:20])])
        per = []
        for repeat in range(3):
            problems = [make(G) for G in _grasps_of(g, perturbed_geometry(g, BATCH, seed=10 + repeat))]
            start = time.perf_counter()
            run(problems)
            per.append((time.perf_counter() - start) / BATCH * 1e6)
        rows[f"batch method, {name}, per problem ({BATCH} new grasps)"] = float(np.median(per))
    loop = GraspLoop(models, mu, bounds=B)
    for name, ask in (
        ("force_closure", lambda PP, NN: loop.force_closure(PP, NN)),
        ("existence", lambda PP, NN: loop.existence(PP, NN, F)),
        ("optimal_forces", lambda PP, NN: loop.optimal_forces(PP, NN, F)),
        ("capacity", lambda PP, NN: loop.capacity(PP, NN, d)),
    ):
        per = []
        for repeat in range(4):
            geo = perturbed_geometry(g, BATCH, seed=20 + repeat)
            PP, NN = np.array([p for p, _ in geo]), np.array([n for _, n in geo])
            start = time.perf_counter()
            ask(PP, NN)
            per.append((time.perf_counter() - start) / BATCH * 1e6)
        rows[f"GraspLoop.{name}, per grasp of (1000, 4, 3) arrays, build included"] = float(np.median(per[1:]))
    say("batches measured")
    return rows


def report(rows: dict[str, float | None], calls: int) -> str:
    anchor = rows["QOCO generated force closure, a new G each call"]
    lines = [
        "# The public functions beside the generated-code anchor",
        "",
        f"Four-finger box grasp (4 pcwf contacts, mu 0.5, force box [-10, 10]); medians of {calls} calls;",
        "ratio: time over the QOCO generated code's, measured in the same run.",
        "",
        "| call | median [us] | / QOCO generated |",
        "|---|---|---|",
    ]
    for name, value in rows.items():
        if value is None:
            lines.append(f"| {name} | not measured | |")
            continue
        ratio = f"{value / anchor:.2f}" if anchor else ""
        lines.append(f"| {name} | {value:.1f} | {ratio} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=300, help="calls per median (default 300)")
    add_output_arguments(parser, "api_speed")
    args = parser.parse_args()
    if args.calls < 10:
        parser.error(f"--calls: {args.calls} is too few for a median (at least 10)")
    out = parsed_output_folder(parser, args, "api_speed")
    rows = measure(args.calls, say=lambda s: print(s, file=sys.stderr))
    text = report(rows, args.calls)
    print(text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "api_speed.md").write_text(text)
    (out / "api_speed.json").write_text(json.dumps({"calls": args.calls, "us": rows}, indent=1))
    print(f"wrote {shown(out / 'api_speed.md')}", file=sys.stderr)


if __name__ == "__main__":
    main()
