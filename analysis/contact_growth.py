"""How the public functions' time grows with the number of contacts, single and batched.

Problem: issue 11 asks that the time of every question grow at most linearly in the number of
contacts, from 2 to 20, for a single question and per problem of a batch. This script times
what users call on seeded random grasps of ``handgrasp bench`` (contacts on the unit sphere,
inward normals, ``mu`` in [0.3, 1], a contact-force box of +-4 N, a wrench made from forces
strictly inside the cones) of 2, 3, 4, 5, 8, 12 and 20 contacts:

1. single: ``check_force_closure``, ``check_existence``, ``optimize_forces`` and
   ``wrench_capacity`` (the ``auto`` backend) on a prebuilt grasp, the median of ``--calls``
   calls, then the median over ``--grasps`` grasps of the size;
2. batched: the ``auto`` solver's ``force_closure_batch``, ``existence_batch``,
   ``optimization_batch`` and ``capacity_batch`` on ``--batch`` new grasps (each grasp of
   step 1 slightly moved, as a control loop sees it), time per problem, the median of three
   batches.

The exponent ``e`` of ``time ~ contacts^e`` is the least-squares slope of the logs over all
sizes (the bench's rule); the target is ``e <= 1``. Small grasps are cheap for reasons that do
not scale (a grasp of 2 contacts has rank 5, and its questions end early), so the slope from
4 contacts on is given beside it.

Run: ``python analysis/contact_growth.py [--models pcwf,sfce] [--calls N] [--grasps N] [--batch N]
[--out DIR | --update-results]``; writes ``contact_growth.md`` and ``contact_growth.json`` into
``out/contact_growth/`` of the current folder, or DIR.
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

from analysis.api_speed import median_us  # noqa: E402  (the same timing rule as that script's)
from handgrasp import (  # noqa: E402
    CapacityProblem,
    ExistenceProblem,
    ForceClosureProblem,
    OptimizationProblem,
    check_existence,
    check_force_closure,
    get_solver,
    optimize_forces,
    wrench_capacity,
)
from handgrasp.bench.report import _slope  # noqa: E402
from handgrasp.bench.runner import MODELS, _grasps_of, make_problems, perturbed_geometry  # noqa: E402
from handgrasp.files.outputs import add_output_arguments, parsed_output_folder, shown  # noqa: E402

#: Contact counts measured (those of ``handgrasp bench``).
SIZES = (2, 3, 4, 5, 8, 12, 20)
#: The questions, in the report's order.
QUESTIONS = ("force closure", "existence", "MAXDET", "capacity")
#: The capacity's direction: the object's weight [N, N m].
DIRECTION = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])


def _singles(problem: OptimizationProblem) -> dict:
    g, F, B = problem.grasp, problem.wrench, problem.bounds
    return {
        "force closure": lambda: check_force_closure(g),
        "existence": lambda: check_existence(g, F, B),
        "MAXDET": lambda: optimize_forces(g, F, B),
        "capacity": lambda: wrench_capacity(g, DIRECTION, B),
    }


def _batches(solver, problem: OptimizationProblem) -> dict:
    F, B = problem.wrench, problem.bounds
    return {
        "force closure": (lambda G: ForceClosureProblem(G), solver.force_closure_batch),
        "existence": (lambda G: ExistenceProblem(G, B, F), solver.existence_batch),
        "MAXDET": (lambda G: OptimizationProblem(G, B, F), solver.optimization_batch),
        "capacity": (lambda G: CapacityProblem(G, B, DIRECTION, np.zeros(6)), solver.capacity_batch),
    }


def measure_size(k: int, model: str, calls: int, grasps: int, batch: int) -> dict[str, dict[str, float]]:
    """Single and per-problem batch medians [us] of the four questions on grasps of ``k``
    contacts of ``model``."""
    problems = make_problems(k, model, "box", grasps, seed=3)
    single = {q: float(np.median([median_us(_singles(p)[q], calls) for p in problems])) for q in QUESTIONS}
    solver = get_solver("auto")
    batched = {}
    for q in QUESTIONS:
        per = []
        for repeat in range(3):
            template = problems[repeat % len(problems)]
            make, run = _batches(solver, template)[q]
            moved = perturbed_geometry(template.grasp, batch, seed=repeat)
            fresh = [make(G) for G in _grasps_of(template.grasp, moved)]
            if repeat == 0:
                run(fresh[:20])  # the first call of a kernel loads it
            start = time.perf_counter()
            run(fresh)
            per.append((time.perf_counter() - start) / batch * 1e6)
        batched[q] = float(np.median(per))
    return {"single": single, "batch": batched}


def exponents(times: dict[int, dict], way: str, q: str) -> tuple[float, float]:
    """The slope over every size and from 4 contacts on."""
    pts = [(k, times[k][way][q]) for k in sorted(times)]
    return _slope(pts), _slope([(k, t) for k, t in pts if k >= 4])


def report(result: dict) -> str:
    lines = [
        "# Growth of the public functions' time with the number of contacts",
        "",
        f"Seeded random grasps of `handgrasp bench` with a +-4 N force box; single: median of "
        f"{result['calls']} calls on a prebuilt grasp, median over {result['grasps']} grasps; batch: "
        f"per problem of {result['batch']} new grasps, median of 3 batches. `auto` backend. "
        "e: exponent of time ~ contacts^e (least squares on logs), target <= 1.",
        "",
    ]
    worst = []
    for model, times in result["models"].items():
        times = {int(k): v for k, v in times.items()}
        lines += [
            f"## {model}",
            "",
            "| question | way | " + " | ".join(f"k={k} [us]" for k in sorted(times)) + " | e (2-20) | e (4-20) |",
            "|---|---|" + "---|" * (len(times) + 2),
        ]
        for q in QUESTIONS:
            for way in ("single", "batch"):
                e_all, e_4 = exponents(times, way, q)
                worst.append((e_all, model, q, way))
                cells = " | ".join(f"{times[k][way][q]:.1f}" for k in sorted(times))
                lines.append(f"| {q} | {way} | {cells} | {e_all:.2f} | {e_4:.2f} |")
        lines.append("")
    e, model, q, way = max(worst)
    verdict = "met" if e <= 1.0 else "not met"
    lines.append(f"Worst exponent (2-20): {e:.2f} ({model}, {q}, {way}): target <= 1 {verdict}.")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", default="pcwf,sfce", help="contact models, comma-separated (default pcwf,sfce)")
    parser.add_argument("--calls", type=int, default=100, help="calls per single median (default 100)")
    parser.add_argument("--grasps", type=int, default=5, help="grasps per size for the single rows (default 5)")
    parser.add_argument("--batch", type=int, default=400, help="problems per batch (default 400)")
    add_output_arguments(parser, "contact_growth")
    args = parser.parse_args()
    models = [m.strip() for m in args.models.split(",") if m.strip()]
    for m in models:
        if m not in MODELS:
            parser.error(f"--models: {m!r} is not a contact model (one of {', '.join(MODELS)})")
    for name in ("calls", "grasps", "batch"):
        if getattr(args, name) < (10 if name != "grasps" else 1):
            parser.error(f"--{name}: {getattr(args, name)} is too few")
    out = parsed_output_folder(parser, args, "contact_growth")
    result: dict = {"calls": args.calls, "grasps": args.grasps, "batch": args.batch, "models": {}}
    for model in models:
        result["models"][model] = {}
        for k in SIZES:
            start = time.perf_counter()
            result["models"][model][k] = measure_size(k, model, args.calls, args.grasps, args.batch)
            print(f"{model} k={k}: {time.perf_counter() - start:.1f} s", file=sys.stderr)
    text = report(result)
    print(text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "contact_growth.md").write_text(text)
    (out / "contact_growth.json").write_text(json.dumps(result, indent=1))
    print(f"wrote {shown(out / 'contact_growth.md')}", file=sys.stderr)


if __name__ == "__main__":
    main()
