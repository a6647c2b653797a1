"""Robustness of the native solver on the stress sets of issue 7, against cvxpy.

Problem: on seeded stress families (2 to 50 contacts; mu 0.01..2 and mu_t 1e-4..0.5; wrenches
1e-6..1e6 N; positions 1e-3..10 m, in m and in mm; near-degenerate grasps; box bounds barely
feasible and barely infeasible), compare native's force-closure, existence and MAXDET answers
with cvxpy (SOC form, Clarabel, tolerance 1e-10). Count per family: agreements, wrong answers
(must be 0), undecided answers (native said it could not decide) and why, and cases where the
reference itself is unclear.

Run: ``python analysis/stress.py [--full] [--out DIR | --update-results]`` (``--full``: 10x
more cases); writes ``stress.md`` into ``out/stress/`` of the current folder, or DIR;
``--update-results`` regenerates the committed ``analysis/results/stress.md``.
"""

from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from handgrasp import CapacityProblem, get_solver  # noqa: E402
from handgrasp.files.outputs import add_output_arguments, parsed_output_folder  # noqa: E402
from tests.stress_sets import FAMILIES, family_boundary, judge  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="10x more cases per family")
    add_output_arguments(parser, "stress")
    args = parser.parse_args()
    out = parsed_output_folder(parser, args, "stress")
    n = 100 if args.full else 10
    native, reference = get_solver("native"), get_solver("cvxpy", form="soc", tol=1e-10)

    def capacity(g, d, bounds):
        r = reference.capacity(CapacityProblem(g, bounds, d))
        return r.capacity if r.status == "optimal" else np.nan

    families = dict(FAMILIES)
    families["boundary"] = lambda rng, k: family_boundary(rng, k, capacity)
    lines = [
        "# Native solver on the stress sets (reference: cvxpy SOC on Clarabel, tol 1e-10)",
        "",
        "| family | cases | questions | agree | wrong | undecided | reference unclear | time [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    reasons: collections.Counter = collections.Counter()
    wrong_cases = []
    for name, family in families.items():
        rng = np.random.default_rng(sum(map(ord, name)) + (1000 if args.full else 0))
        counts: collections.Counter = collections.Counter()
        cases = 0
        start = time.perf_counter()
        for case in family(rng, n):
            cases += 1
            for verdict in judge(case, native, reference):
                counts[verdict.outcome] += 1
                if verdict.outcome == "undecided":
                    reasons[f"{name}/{verdict.question}: {verdict.detail}"] += 1
                if verdict.outcome == "wrong":
                    wrong_cases.append(f"{name} {case.label} {verdict.question}: {verdict.detail}")
        elapsed = time.perf_counter() - start
        total = sum(counts.values())
        lines.append(
            f"| {name} | {cases} | {total} | {counts['agree']} | {counts['wrong']} | {counts['undecided']} "
            f"| {counts['unclear']} | {elapsed:.1f} |"
        )
        print(lines[-1], flush=True)
    lines += ["", "Undecided answers and why:", ""]
    lines += [f"- {reason}: {count}" for reason, count in reasons.most_common()] or ["- none"]
    lines += ["", "Wrong answers:", ""]
    lines += [f"- {w}" for w in wrong_cases] or ["- none"]
    text = "\n".join(lines)
    print(text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "stress.md").write_text(text + "\n")
    print(f"wrote {out / 'stress.md'}")


if __name__ == "__main__":
    main()
