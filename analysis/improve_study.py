"""``improve`` against a posture sweep: which finds the better grasp for the same evaluations?

Problem: from a grasp in contact, raise its force-closure margin (or its payload) by changing
the posture while the fingertips stay on the object. Two ways, each given the same budget of
evaluations (one evaluation: a trial posture, its contact IK and the answer there; or one
derivative):

- ``improve`` (:func:`handgrasp.gradients.improve.improve_grasp`): the exact derivative per
  joint, projected on the contact constraints, a step, the contact IK, kept when it helps;
- a random posture sweep around the same grasp: each joint moved uniformly within +-delta
  (0.1 and 0.3 rad) from the start, clipped into the limits, brought back onto the object by
  the same contact IK (the same collision margin, no new overlap of links than at the start),
  the best sample kept.

Grasps: 16 of the Allegro sphere study's grasps with force closure (spread over its radii and
places; the study's postures, ``ik: false``; the 1 mm collision margin of the study), and 9
grasps of the three-finger hand (spheres of radius 3-4 cm at three places above the palm, the
example document's plain contact IK and its point contacts; no collision margin, as the
example: its links overlap, and neither method may add an overlap).

Run: ``python analysis/improve_study.py [--budget N] [--quick] [--out DIR | --update-results]``.
Writes ``improve.md`` and its figures (``improve_*.png``) to ``out/improve_study/`` or DIR;
``--update-results`` to ``analysis/results/``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
STUDY = ROOT / "analysis" / "results" / "allegro_sphere_study" / "sweep" / "results.parquet"
DELTAS = (0.1, 0.3)
OBJECTIVES = ("force_closure_margin", "payload")
SEED = 14


def allegro_grasps(count: int) -> list[tuple[str, dict]]:
    """``count`` grasps with force closure of the Allegro sphere study, spread over its samples:
    the study's document at the sample's sphere and posture, ``ik: false``."""
    import pyarrow.parquet as pq
    import yaml

    rows = [r for r in pq.read_table(STUDY).to_pylist() if r["status"] == "ok" and r["force_closure.answer"]]
    rows.sort(key=lambda r: r["sample"])
    picks = [rows[int(i)] for i in np.linspace(0, len(rows) - 1, count).round()]
    base = yaml.safe_load((EXAMPLES / "allegro_sphere.yaml").read_text())
    base.pop("force_bounds", None)  # as in the study: the joints alone limit the payload
    out = []
    for r in picks:
        doc = json.loads(json.dumps(base))
        doc["object"]["radius"] = r["object.radius"]
        doc["object"]["position"] = [r["object.position[0]"], 0.0, r["object.position[2]"]]
        doc["posture"] = {k[2:]: float(v) for k, v in r.items() if k.startswith("q.")}
        doc["ik"] = False
        x, z = r["object.position[0]"], r["object.position[2]"]
        label = f"r{r['object.radius'] * 100:.1f} x{x * 100:.1f} z{z * 100:.0f}"
        out.append((label, doc))
    return out


def three_finger_grasps(quick: bool) -> list[tuple[str, dict]]:
    """Spheres of radius 3, 3.5, 4 cm at three places above the three-finger hand's palm, the
    example document's plain contact IK."""
    import yaml

    base = yaml.safe_load((EXAMPLES / "three_finger_sphere.yaml").read_text())
    out = []
    for radius in (0.03, 0.035) if quick else (0.03, 0.035, 0.04):
        for dx, dz in ((0.0, 0.0), (0.006, -0.005), (-0.006, 0.005))[: 2 if quick else 3]:
            doc = json.loads(json.dumps(base))
            doc["object"]["radius"] = radius
            doc["object"]["position"] = [0.005 + dx, 0.002, 0.10 + dz]
            out.append((f"r{radius * 100:.1f} dx{dx * 1000:+.0f} dz{dz * 1000:+.0f} mm", doc))
    return out


def sweep_best(read, objective: str, budget: int, delta: float, margin: float | None, rng) -> list[float]:
    """Best score after each of ``budget`` random postures (``-inf`` until one succeeds)."""
    from handgrasp.core.exceptions import InvalidInputError
    from handgrasp.gradients.improve import OBJECTIVES as SIGNS
    from handgrasp.gradients.improve import _pairs, answer_value
    from handgrasp.hand.contact_ik import solve_contact_ik
    from handgrasp.solvers import get_solver

    backend = get_solver("auto")
    start = read.grasp
    hand = start.posture.hand
    sign = SIGNS[objective]
    pairs = _pairs(start)
    best = sign * answer_value(start, objective, backend)
    q0 = start.posture.values
    curve = []
    for _ in range(budget):
        trial = np.clip(q0 + rng.uniform(-delta, delta, q0.size), hand.lower_limits, hand.upper_limits)
        ik = solve_contact_ik(
            hand, trial, start.object, list(start.fingers), tolerance=1e-7, collision_margin=margin, restarts=0
        )
        if ik.success:
            try:
                grasp = read.at(ik.posture)
            except InvalidInputError:
                grasp = None
            if grasp is not None and _pairs(grasp) <= pairs:
                best = max(best, sign * answer_value(grasp, objective, backend))
        curve.append(sign * best)
    return curve


def improve_curve(read, objective: str, budget: int, margin: float | None) -> tuple[list[float], dict]:
    """The score after each evaluation of ``improve`` (the last kept step's), and its summary."""
    from handgrasp.gradients.improve import improve_grasp

    t = time.perf_counter()
    result = improve_grasp(read.grasp, read.at, objective, collision_margin=margin, max_evaluations=budget)
    elapsed = time.perf_counter() - t
    curve = []
    score, steps = result.before, list(result.history)
    for e in range(1, budget + 1):
        while steps and steps[0].evaluations <= e:
            score = steps.pop(0).score
        curve.append(score)
    return curve, {"stop": result.stop, "evaluations": result.evaluations, "time": elapsed, "steps": result.iterations}


def run_hand(name: str, grasps, budget: int, margin: float | None, rng, log) -> dict:
    from handgrasp.files.hand_document import read_hand_document
    from handgrasp.gradients.improve import answer_value
    from handgrasp.solvers import get_solver

    out: dict = {}
    for objective in OBJECTIVES:
        rows = []
        for label, doc in grasps:
            try:
                read = read_hand_document(doc, EXAMPLES)
            except Exception as err:  # a grasp the IK cannot set up: reported, not studied
                log(f"  {name} {label}: skipped ({type(err).__name__}: {err})")
                continue
            t = time.perf_counter()
            imp, info = improve_curve(read, objective, budget, margin)
            sweeps = {}
            sweep_time = {}
            for delta in DELTAS:
                t2 = time.perf_counter()
                sweeps[delta] = sweep_best(read, objective, budget, delta, margin, rng)
                sweep_time[delta] = time.perf_counter() - t2
            start = answer_value(read.grasp, objective, get_solver("auto"))
            rows.append(
                {
                    "grasp": label,
                    "start": start,
                    "improve": imp,
                    "sweeps": {str(d): c for d, c in sweeps.items()},
                    "improve_info": info,
                    "sweep_time": {str(d): s for d, s in sweep_time.items()},
                }
            )
            log(
                f"  {name} {objective} {label}: start {start:.4g}, improve {imp[-1]:.4g} ({info['stop']}), "
                + ", ".join(f"sweep {d} {c[-1]:.4g}" for d, c in sweeps.items())
                + f"  [{time.perf_counter() - t:.1f} s]"
            )
        out[objective] = rows
    return out


def _gain(score: float, start: float) -> float:
    return (score - start) / abs(start) if np.isfinite(score) and start else np.nan


def evaluations_to_reach(curve: list[float], target: float) -> int | None:
    for i, v in enumerate(curve):
        if v >= target:
            return i + 1
    return None


def figures(results: dict, budget: int, out: Path) -> list[str]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    names = []
    panels = [(hand, objective) for hand in results for objective in OBJECTIVES]
    fig = Figure(figsize=(4.2 * len(OBJECTIVES), 3.3 * len(results)), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(results), len(OBJECTIVES), squeeze=False)
    x = np.arange(1, budget + 1)
    for (hand, objective), ax in zip(panels, axes.flat):
        rows = results[hand][objective]
        if not rows:
            continue
        series = {"improve": np.array([[_gain(v, r["start"]) for v in r["improve"]] for r in rows])}
        for d in DELTAS:
            series[f"sweep +-{d} rad"] = np.array([[_gain(v, r["start"]) for v in r["sweeps"][str(d)]] for r in rows])
        for label, data in series.items():
            med = np.nanmedian(data, axis=0) * 100
            lo, hi = np.nanpercentile(data, 25, axis=0) * 100, np.nanpercentile(data, 75, axis=0) * 100
            ax.plot(x, med, label=label)
            ax.fill_between(x, lo, hi, alpha=0.2)
        ax.set_title(f"{hand}: {objective} ({len(rows)} grasps)", fontsize=9)
        ax.set_xlabel("evaluations", fontsize=8)
        ax.set_ylabel("gain over the start [%]", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("median gain (25-75 % band) against the evaluations spent", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "improve_curves.png")
    names.append("improve_curves.png")

    fig = Figure(figsize=(4.2 * len(OBJECTIVES), 3.6 * len(results)), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(results), len(OBJECTIVES), squeeze=False)
    for (hand, objective), ax in zip(panels, axes.flat):
        rows = results[hand][objective]
        if not rows:
            continue
        a = np.array([_gain(r["improve"][-1], r["start"]) for r in rows]) * 100
        for d, marker in zip(DELTAS, "os"):
            b = np.array([_gain(r["sweeps"][str(d)][-1], r["start"]) for r in rows]) * 100
            ax.scatter(b, a, marker=marker, s=18, label=f"sweep +-{d} rad")
        top = np.nanmax(np.abs(np.concatenate([a, [1.0]])))
        ax.plot([0, top], [0, top], color="grey", lw=0.8)
        ax.set_xlabel(f"best sweep sample, gain [%] ({budget} evaluations)", fontsize=8)
        ax.set_ylabel(f"improve, gain [%] ({budget} evaluations)", fontsize=8)
        ax.set_title(f"{hand}: {objective}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("per grasp: improve (up) against the sweep's best (right); above the line improve wins", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "improve_per_grasp.png")
    names.append("improve_per_grasp.png")
    return names


def report(results: dict, budget: int, seconds: float, out: Path, figure_names: list[str], quick: bool) -> str:
    checkpoints = [b for b in (5, 10, 20, 40, 60, 120) if b <= budget]
    lines = [
        "# `improve` against a posture sweep with the same evaluations",
        "",
        "Generated by `python analysis/improve_study.py"
        + (" --quick" if quick else "")
        + f" --budget {budget}` in {seconds:.0f} s. One evaluation is a trial posture (its contact IK, then the "
        "answer there) or one derivative; both methods use the same contact IK, collision margin and the rule that "
        "no pair of links may overlap that did not at the start.",
        "",
        "- **improve**: `handgrasp improve` (the answer's exact derivative per joint, projected on the contact "
        "constraints, a step, the contact IK; a step is kept when the answer grew), stopped at the budget.",
        f"- **sweep +-delta**: postures drawn uniformly within +-delta rad of the start in every joint (seed {SEED}), "
        "clipped into the limits, brought onto the object by the contact IK; the best sample so far.",
        "",
        "Grasps: Allegro: 16 grasps with force closure of the Allegro sphere study (their postures and spheres, the "
        "example document without its force box, URDF efforts 15 N m, 1 mm collision margin). Three-finger hand: "
        "spheres of radius 3-4 cm at three places above the palm, the example document (point contacts, plain "
        "contact IK without collision margin: its links overlap at the start, neither method may add an overlap).",
        "",
    ]
    lines += [f"## Summary ({budget} evaluations per method and grasp)", ""]
    lines += [
        "| hand | answer | grasps | improve: median gain | "
        + " | ".join(f"sweep +-{d}: median gain | improve better" for d in DELTAS)
        + " |"
    ]
    lines += ["|---|---|---:|---:|" + "---:|---:|" * len(DELTAS)]
    for hand, per in results.items():
        for objective in OBJECTIVES:
            rows = per[objective]
            if not rows:
                continue
            imp = np.array([_gain(r["improve"][-1], r["start"]) for r in rows])
            cells = [hand, objective, str(len(rows)), f"{np.nanmedian(imp):+.1%}"]
            for d in DELTAS:
                sw = np.array([_gain(r["sweeps"][str(d)][-1], r["start"]) for r in rows])
                wins = int(np.sum(np.nan_to_num(imp, nan=-np.inf) > np.nan_to_num(sw, nan=-np.inf)))
                cells += [f"{np.nanmedian(sw):+.1%}", f"{wins} of {len(rows)}"]
            lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    for hand, per in results.items():
        for objective in OBJECTIVES:
            rows = per[objective]
            if not rows:
                continue
            lines += [f"## {hand}: {objective}", ""]
            header = "| evaluations | improve: median gain | " + " | ".join(
                f"sweep +-{d}: median gain | improve better" for d in DELTAS
            )
            lines += [header + " |", "|---:|---:|" + "---:|---:|" * len(DELTAS)]
            for b in checkpoints:
                imp = np.array([_gain(r["improve"][b - 1], r["start"]) for r in rows])
                cells = [f"{b}", f"{np.nanmedian(imp):+.1%}"]
                for d in DELTAS:
                    sw = np.array([_gain(r["sweeps"][str(d)][b - 1], r["start"]) for r in rows])
                    wins = int(np.sum(np.nan_to_num(imp, nan=-np.inf) > np.nan_to_num(sw, nan=-np.inf)))
                    cells += [f"{np.nanmedian(sw):+.1%}", f"{wins} of {len(rows)}"]
                lines.append("| " + " | ".join(cells) + " |")
            need = []
            for r in rows:
                target = max(r["sweeps"][str(d)][-1] for d in DELTAS)
                need.append(evaluations_to_reach(r["improve"], target) if target > r["start"] else 1)
            reached = [n for n in need if n is not None]
            times = [r["improve_info"]["time"] for r in rows]
            sweep_times = [r["sweep_time"][str(DELTAS[0])] for r in rows]
            stops: dict[str, int] = {}
            for r in rows:
                key = r["improve_info"]["stop"].split(":")[0]
                stops[key] = stops.get(key, 0) + 1
            lines += [
                "",
                f"Improve reached the better sweep's best of {budget} samples within {budget} evaluations in "
                f"{len(reached)} of {len(rows)} grasps"
                + (f", after a median {np.median(reached):.0f} evaluations" if reached else "")
                + f". Time per grasp: improve {np.median(times):.2f} s, a sweep of "
                f"{budget} samples {np.median(sweep_times):.2f} s (medians). Improve stopped: "
                + ", ".join(f"{k} ({v})" for k, v in sorted(stops.items()))
                + ".",
                "",
                "| grasp | start | improve | " + " | ".join(f"sweep +-{d}" for d in DELTAS) + " |",
                "|---|---:|---:|" + "---:|" * len(DELTAS),
            ]
            for r in rows:
                lines.append(
                    f"| {r['grasp']} | {r['start']:.4g} | {r['improve'][-1]:.4g} | "
                    + " | ".join(f"{r['sweeps'][str(d)][-1]:.4g}" for d in DELTAS)
                    + " |"
                )
            lines.append("")
    for name in figure_names:
        lines += [f"![{name}]({name})", ""]
    lines += [
        "Reading: the climb follows one path and spends its evaluations where the answer grows; the sweep spreads "
        "them over a box of postures around the start. Both are local (the sweep by its delta, improve by its "
        "start); neither claims the best posture of the hand for that sphere.",
        "",
    ]
    text = "\n".join(lines)
    (out / "improve.md").write_text(text, encoding="utf-8")
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=60, help="evaluations per method and grasp (default 60)")
    parser.add_argument("--quick", action="store_true", help="4 Allegro and 4 three-finger grasps (tests)")
    from handgrasp.files.outputs import add_output_arguments, parsed_output_folder

    add_output_arguments(parser, "improve_study")
    args = parser.parse_args(argv)
    out: Path = parsed_output_folder(parser, args, "improve_study")
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(SEED)
    t = time.perf_counter()

    def log(message: str) -> None:
        print(message, flush=True)

    results = {
        "Allegro": run_hand("Allegro", allegro_grasps(4 if args.quick else 16), args.budget, 1e-3, rng, log),
        "three-finger": run_hand("three-finger", three_finger_grasps(args.quick), args.budget, None, rng, log),
    }
    seconds = time.perf_counter() - t
    (out / "improve.json").write_text(json.dumps(results), encoding="utf-8")
    names = figures(results, args.budget, out)
    report(results, args.budget, seconds, out, names, args.quick)
    print(f"wrote {out / 'improve.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
