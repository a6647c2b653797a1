"""Native against cvxpy on randomized grasps: how close, how often the same yes/no.

Problem: on seeded random grasps of 2 to 8 contacts of mixed models (contacts on a unit
sphere, inward normals, mu in [0.3, 1], mu_t in [0.01, 0.2]), with no bounds, a force box, or
joint-effort bounds, compare the native solver with cvxpy (SOC form, Clarabel at 1e-10):
force-closure margins, existence decisions and margins, MAXDET objectives and forces.

Run: ``python analysis/agreement.py [N] [--out DIR | --update-results]`` (N grasps, default
60); writes ``agreement.md`` into ``out/agreement/`` of the current folder, or DIR;
``--update-results`` regenerates the committed ``analysis/results/agreement.md``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from handgrasp import Bounds, Contact, ExistenceProblem, ForceClosureProblem, Grasp, OptimizationProblem, get_solver
from handgrasp.files.outputs import add_output_arguments, output_folder, parsed_output_folder

MODELS = ("pcwf", "sfce", "sfcl")


def random_grasp(rng: np.random.Generator, k: int) -> Grasp:
    contacts = []
    for _ in range(k):
        p = rng.normal(size=3)
        p /= np.linalg.norm(p)
        model = str(rng.choice(MODELS))
        mu_t = None if model == "pcwf" else rng.uniform(0.01, 0.2)
        contacts.append(Contact(p, -p, model, rng.uniform(0.3, 1.0), mu_t, rng.normal(size=3)))
    return Grasp(tuple(contacts))


def interior_force(rng: np.random.Generator, grasp: Grasp) -> np.ndarray:
    """Strictly inside every cone: normal 0.2..0.6, tangential and torsion 30% of the limits."""
    parts = []
    for c in grasp.contacts:
        x3 = rng.uniform(0.2, 0.6)
        v = rng.normal(size=3)
        v *= 0.3 * rng.uniform() / np.linalg.norm(v)
        if c.model == "pcwf":
            parts.append([c.mu * x3 * v[0], c.mu * x3 * v[1], x3])
        else:
            parts.append([0.5 * c.mu * x3 * v[0], 0.5 * c.mu * x3 * v[1], x3, 0.5 * c.mu_t * x3 * v[2]])
    return np.concatenate(parts)


def main(n: int = 60, out: Path | None = None) -> None:
    """Compare on ``n`` grasps; write ``agreement.md`` into ``out`` (default ``out/agreement``)."""
    out = output_folder(out, "agreement")
    native = get_solver("native")
    ref = get_solver("cvxpy", form="soc", tol=1e-10)
    rng = np.random.default_rng(2026)
    stats: dict[str, list[float]] = {k: [] for k in ("fc_margin", "ex_margin", "objective_rel", "force_abs")}
    decisions = {"closure": [0, 0], "existence": [0, 0]}  # [same, compared]
    skipped = 0
    for i in range(n):
        k = 2 + i % 7
        g = random_grasp(rng, k)
        kind = i % 3
        if kind == 0:
            bounds = Bounds()
        elif kind == 1:
            bounds = Bounds(-4.0, 4.0)
        else:
            nj = 2 * k
            J = rng.normal(size=(g.m, nj)) * 0.05
            bounds = Bounds(-6.0, 6.0, J, rng.normal(size=nj) * 0.02, -np.full(nj, 0.3), np.full(nj, 0.3))
        a, b = native.force_closure(ForceClosureProblem(g)), ref.force_closure(ForceClosureProblem(g))
        stats["fc_margin"].append(abs(a.margin - b.margin))
        if abs(b.margin) > 1e-6:
            decisions["closure"][0] += a.has_force_closure == b.has_force_closure
            decisions["closure"][1] += 1
        for F in (g.G @ interior_force(rng, g), rng.normal(size=6) * 3):
            p = ExistenceProblem(g, bounds, F)
            a, b = native.existence(p), ref.existence(p)
            if np.isfinite(b.margin):
                stats["ex_margin"].append(abs(a.margin - b.margin))
            if abs(b.margin) > 1e-6 * max(1.0, np.abs(F).max()):
                decisions["existence"][0] += a.feasible == b.feasible
                decisions["existence"][1] += 1
        F = g.G @ interior_force(rng, g)
        p = OptimizationProblem(g, bounds, F, rng.uniform(0.5, 2.0, g.k))
        a, b = native.optimization(p), ref.optimization(p)
        if a.status == b.status == "optimal":
            stats["objective_rel"].append(abs(a.objective - b.objective) / max(1.0, abs(b.objective)))
            stats["force_abs"].append(float(np.abs(a.force - b.force).max() / max(1.0, np.abs(a.force).max())))
        else:
            skipped += 1
    lines = [
        "# Native against cvxpy (SOC form, Clarabel, tolerance 1e-10)",
        "",
        f"{n} random grasps, 2 to 8 contacts, mixed models; no bounds, box [-4, 4], or joint efforts.",
        "",
        "| quantity | median | max |",
        "|---|---|---|",
    ]
    for key, label in (
        ("fc_margin", "force-closure margin, absolute difference"),
        ("ex_margin", "existence margin, absolute difference"),
        ("objective_rel", "MAXDET objective, relative difference"),
        ("force_abs", "MAXDET force, max difference / max(1, max |x|)"),
    ):
        values = np.array(stats[key])
        lines.append(f"| {label} | {np.median(values):.2e} | {values.max():.2e} |")
    lines += [
        "",
        f"Same force-closure decision: {decisions['closure'][0]} of {decisions['closure'][1]} clear cases.",
        f"Same existence decision: {decisions['existence'][0]} of {decisions['existence'][1]} clear cases.",
        f"MAXDET cases not compared (a solver did not report optimal): {skipped}.",
    ]
    text = "\n".join(lines)
    print(text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "agreement.md").write_text(text + "\n")
    print(f"wrote {out / 'agreement.md'}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("n", nargs="?", type=int, default=60, help="number of grasps (default 60)")
    add_output_arguments(parser, "agreement")
    args = parser.parse_args()
    main(args.n, parsed_output_folder(parser, args, "agreement"))
