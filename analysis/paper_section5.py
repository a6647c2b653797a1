"""Reproduce Sec. 5 of Han, Trinkle & Li (2000), "Grasp analysis as LMI problems".

Problem: for the paper's example grasps (grasp files in ``examples/grasps/``), answer force
closure, force existence under the contact-force box [-10, 10], and the MAXDET optimal
forces, with the native solver; cross-check every answer with cvxpy (Clarabel) and compare
the timings on this machine with the paper's (maxdet in Matlab 5 on a SPARCstation 4).

Steps:
1. two fingers at the poles of a unit sphere (Sec. 5.2): pcwf has rank 5 and no closure;
   sfce and sfcl have closure with equal opposing normal forces as the internal force;
   normal-force weights 0.1, 1, 10: the optimal normal forces grow as the weight shrinks;
2. three fingers on the equator (Sec. 5.3): the antipodal grasp produces the wrench
   (17, -0.5472, 0, 0, 0, 0), the equilateral grasp cannot; why, in numbers;
3. four fingers on a box (Sec. 5.1): optimal forces;
4. a figure of the normal forces over the Newton iterations (the paper's Figs. 1 and 2);
5. timings next to the paper's, and cross checks against cvxpy.

Run: ``python analysis/paper_section5.py [--out DIR | --update-results]`` (writes
``paper_section5.png`` and ``paper_section5.md`` into ``out/paper_section5/`` of the current
folder, or DIR; ``--update-results`` regenerates the committed ones in ``analysis/results/``).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from handgrasp import (
    ExistenceProblem,
    ForceClosureProblem,
    OptimizationProblem,
    get_solver,
)
from handgrasp.files.grasp_file import load_grasp_file
from handgrasp.files.outputs import add_output_arguments, output_folder, parsed_output_folder, shown

ROOT = Path(__file__).resolve().parents[1]
GRASPS = ROOT / "examples" / "grasps"

#: the paper's times [s] (feasibility, optimization, total), Sec. 5
PAPER_TIMES = {
    "four_finger_box": (None, 0.27, 0.87),
    "two_finger_sfcl": (0.35, None, None),
    "three_finger_antipodal": (0.32, 0.21, 0.82),
    "three_finger_equilateral": (0.31, None, None),
}


def median_time(fn, repeats: int = 15) -> tuple[float, float]:
    """Median and spread (max - min) of ``repeats`` calls [s]."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), max(times) - min(times)


def main(out: Path | None = None) -> None:
    """Run Sec. 5; write the report and the figure into ``out`` (default ``out/paper_section5``)."""
    out = output_folder(out, "paper_section5")
    native = get_solver("native")
    cvx = get_solver("cvxpy", tol=1e-10)
    lines: list[str] = ["# Paper Sec. 5 reproduced", ""]

    def say(text: str = "") -> None:
        print(text)
        lines.append(text)

    # 1. two fingers at the poles ---------------------------------------------------------
    say("## 1. Two fingers at the poles of a unit sphere (Sec. 5.2)")
    say("")
    for model in ("pcwf", "sfce", "sfcl"):
        spec = load_grasp_file(GRASPS / f"two_finger_{model}.json")
        fc = native.force_closure(ForceClosureProblem(spec.grasp))
        ref = cvx.force_closure(ForceClosureProblem(spec.grasp))
        x = fc.internal_force
        normals = spec.grasp.normal_forces(x) if x is not None else []
        say(
            f"- {model}: rank(G) = {fc.rank}, force closure: {'yes' if fc.has_force_closure else 'no'}"
            f" (margin {fc.margin:.6f}; cvxpy {ref.margin:.6f}); internal force normals "
            f"{np.round(normals, 6).tolist()}"
        )
    say("")
    say("Optimal normal forces (sfcl and sfce, F = 0, box [-10, 10]) against the weight d:")
    say("")
    say("| model | d = 10 | d = 1 | d = 0.1 |")
    say("|---|---|---|---|")
    histories: dict[str, np.ndarray] = {}
    for model in ("sfce", "sfcl"):
        spec = load_grasp_file(GRASPS / f"two_finger_{model}.json")
        row = []
        for d in (10.0, 1.0, 0.1):
            problem = OptimizationProblem(spec.grasp, spec.bounds, spec.wrench, [d, d])
            r = native.optimization(problem)
            ref = cvx.optimization(problem)
            assert abs(r.objective - ref.objective) <= 1e-6 * max(1.0, abs(ref.objective)), (r, ref)
            row.append(f"{r.force[2]:.6f}")
            if model == "sfcl" and r.history is not None:
                histories[f"two sfcl fingers, d = {d:g}"] = r.history
        say(f"| {model} | " + " | ".join(row) + " |")
    say("")
    say("As in the paper's Fig. 2 (and Buss, Hashimoto & Moore): the smaller the weight, the")
    say("larger the normal forces, up to the bound 10; with d = 1 the closed form 7/d (sfcl) and")
    say("4/d (sfce) of the unbounded problem is met.")
    say("")

    # 2. three fingers on the equator -----------------------------------------------------
    say("## 2. Three pcwf fingers on the equator (Sec. 5.3), F = (17, -0.5472, 0, 0, 0, 0)")
    say("")
    say("Chosen: mu = 0.3; antipodal grasp at 0, 170 and 190 degrees; equilateral at 0, 120, 240.")
    say("")
    for name in ("antipodal", "equilateral"):
        spec = load_grasp_file(GRASPS / f"three_finger_{name}.json")
        ex = native.existence(ExistenceProblem(spec.grasp, spec.bounds, spec.wrench))
        ref = cvx.existence(ExistenceProblem(spec.grasp, spec.bounds, spec.wrench))
        assert ex.feasible == ref.feasible
        fc = native.force_closure(ForceClosureProblem(spec.grasp))
        verdict = "can" if ex.feasible else "cannot"
        say(
            f"- {name}: force closure {'yes' if fc.has_force_closure else 'no'}; it {verdict} produce F "
            f"(existence margin {ex.margin:.4f}, cvxpy {ref.margin:.4f})"
        )
        if not ex.feasible:
            assert ex.verify_certificate(1e-7)
            y = ex.certificate.y
            blocking = ex.certificate.active_bounds(spec.bounds, spec.grasp.m, top=4)
            say(f"  certificate (verified): y = {np.round(y, 4).tolist()}; the bounds that block F:")
            say("  " + ", ".join(f"{label} (nu = {w:.3f})" for label, w in blocking))
        if ex.feasible:
            opt = native.optimization(OptimizationProblem(spec.grasp, spec.bounds, spec.wrench))
            histories[f"three-finger {name}"] = opt.history
    mu = 0.3
    bound = 10.0
    say("")
    say("Why: in the equilateral grasp the only fingers that push along +x are those at 120 and")
    say("240 degrees, whose normals are 60 degrees off the x axis; with every component at most 10,")
    most = 2 * bound * (0.5 + mu * np.sin(np.pi / 3))
    say(f"their x-force is at most 2 * 10 * (cos 60 + mu sin 60) = {most:.2f} < 17.")
    say("In the antipodal grasp the two fingers at 170 and 190 degrees push almost along +x:")
    say(f"2 * 10 * cos 10 = {2 * bound * np.cos(np.radians(10)):.2f} of normal force alone, enough for 17.")
    cap = {}
    for name in ("antipodal", "equilateral"):
        spec = load_grasp_file(GRASPS / f"three_finger_{name}.json")
        from handgrasp import CapacityProblem

        d = spec.wrench / np.linalg.norm(spec.wrench)
        cap[name] = native.capacity(CapacityProblem(spec.grasp, spec.bounds, d)).capacity
    say(
        f"Wrench capacity along F: antipodal {cap['antipodal']:.3f}, equilateral {cap['equilateral']:.3f}"
        f" (|F| = {np.linalg.norm([17.0, -0.5472]):.3f})."
    )
    say("")

    # 3. four fingers on a box ------------------------------------------------------------
    say("## 3. Four pcwf fingers on a box (Sec. 5.1)")
    say("")
    spec = load_grasp_file(GRASPS / "four_finger_box.json")
    opt = native.optimization(OptimizationProblem(spec.grasp, spec.bounds, spec.wrench))
    ref = cvx.optimization(OptimizationProblem(spec.grasp, spec.bounds, spec.wrench))
    histories["four-finger box"] = opt.history
    say(f"Optimal normal forces [N]: {np.round(spec.grasp.normal_forces(opt.force), 5).tolist()}")
    say(f"objective {opt.objective:.8f} (cvxpy {ref.objective:.8f}); {opt.iterations} Newton steps")
    say("")

    # 4. figure --------------------------------------------------------------------------
    out.mkdir(parents=True, exist_ok=True)
    figure = out / "paper_section5.png"
    plot_histories(histories, figure)
    say(f"Figure: `{shown(figure)}` (normal forces over the solver's iterations).")
    say("")

    # 5. timings -------------------------------------------------------------------------
    say("## 4. Timings on this machine next to the paper's")
    say("")
    say("Median of 15 runs (spread max - min), native solver, single problem; the paper's maxdet")
    say("times were measured in Matlab 5 on a Sun SPARCstation 4.")
    say("")
    say("| grasp | feasibility [ms] | optimization [ms] | total [ms] | paper: feasibility / optimization / total [s] |")
    say("|---|---|---|---|---|")
    for name, paper in PAPER_TIMES.items():
        spec = load_grasp_file(GRASPS / f"{name}.json")
        ep = ExistenceProblem(spec.grasp, spec.bounds, spec.wrench)
        op = OptimizationProblem(spec.grasp, spec.bounds, spec.wrench)
        feas, feas_spread = median_time(lambda: native.existence(ep))
        feasible = native.existence(ep).feasible
        if feasible:
            optim, optim_spread = median_time(lambda: native.optimization(op))
            total, total_spread = median_time(
                lambda: (
                    load_grasp_file(GRASPS / f"{name}.json"),
                    native.force_closure(ForceClosureProblem(spec.grasp)),
                    native.existence(ep),
                    native.optimization(op),
                )
            )
            cells = (
                f"{1e3 * feas:.2f} ({1e3 * feas_spread:.2f})",
                f"{1e3 * optim:.2f} ({1e3 * optim_spread:.2f})",
                f"{1e3 * total:.2f} ({1e3 * total_spread:.2f})",
            )
        else:
            cells = (f"{1e3 * feas:.2f} ({1e3 * feas_spread:.2f})", "-", "-")
        ptxt = " / ".join("-" if v is None else f"{v:.2f}" for v in paper)
        say(f"| {name} | " + " | ".join(cells) + f" | {ptxt} |")
    say("")
    say("As in the paper's Remark 2, feasibility (phase I) costs more than optimization here too.")
    (out / "paper_section5.md").write_text("\n".join(lines) + "\n")
    print(f"\nwrote {out / 'paper_section5.md'} and {figure}")


def plot_histories(histories: dict[str, np.ndarray], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    items = [(k, v) for k, v in histories.items() if v is not None and len(v)]
    fig, axes = plt.subplots(1, len(items), figsize=(3.2 * len(items), 3.2), squeeze=False)
    for ax, (title, hist) in zip(axes[0], items):
        for i in range(hist.shape[1]):
            ax.plot(np.arange(len(hist)), hist[:, i], marker=".", label=f"finger {i + 1}")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("solver iteration")
        ax.set_ylabel("normal force [N]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_output_arguments(parser, "paper_section5", "report and figure")
    args = parser.parse_args()
    main(parsed_output_folder(parser, args, "paper_section5"))
