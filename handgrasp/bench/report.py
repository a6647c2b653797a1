"""``handgrasp bench``'s outputs: the targets judged from the medians, the Markdown report,
the figure and the JSON, written into the output folder (see :mod:`handgrasp.bench.runner`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .runner import ANCHOR_METHODS, BOUNDS, BOX, MARGIN_METHODS, MODELS, fmt_time


def _slope(points: list[tuple[int, float]]) -> float:
    """Exponent of ``time ~ contacts^e`` by least squares on logs."""
    pts = [(k, t) for k, t in points if np.isfinite(t) and t > 0]
    if len(pts) < 2:
        return float("nan")
    x = np.log([p[0] for p in pts])
    y = np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def evaluate_targets(result: dict) -> dict[str, Any]:
    """The issue's targets, judged from the measured medians."""
    sets = result["maxdet"]
    biggest = max(result["config"]["batch_sizes"])
    out: dict[str, Any] = {}
    four = [r for r in sets if r["contacts"] == 4 and r["bounds"] == "box" and r["model"] == "pcwf"]
    if four:
        t = max(r["times"]["native"]["median_s"] for r in four)
        out["single_4_contact_box_us"] = {"value": t * 1e6, "target": 100.0, "stretch": 20.0, "met": t <= 100e-6}
        tb = [r["times"].get(f"native batch {biggest}", {}).get("median_s", np.nan) for r in four]
        rate = 1.0 / max(tb)
        out["batch_4_contact_box_per_s"] = {
            "value": rate,
            "target": 1e5,
            "stretch": 5e5,
            "met": bool(rate >= 1e5),
            "batch": biggest,
        }
    upto12 = [r for r in sets if r["contacts"] <= 12]
    if upto12:
        ratios = [r["times"]["cvxpy"]["median_s"] / r["times"]["native"]["median_s"] for r in upto12]
        clar = [r["times"]["Clarabel solve"]["median_s"] / r["times"]["native"]["median_s"] for r in upto12]
        out["speedup_vs_cvxpy_min"] = {"value": min(ratios), "target": 100.0, "met": bool(min(ratios) >= 100)}
        out["speedup_vs_clarabel_solve_min"] = {"value": min(clar), "target": 1.0, "met": bool(min(clar) > 1)}
    slopes = {}
    for model in MODELS:
        for bounds in BOUNDS:
            pts = [
                (r["contacts"], r["times"]["native"]["median_s"])
                for r in sets
                if r["model"] == model and r["bounds"] == bounds
            ]
            pts_b = [
                (r["contacts"], r["times"].get(f"native batch {biggest}", {}).get("median_s", np.nan))
                for r in sets
                if r["model"] == model and r["bounds"] == bounds
            ]
            if len(pts) >= 3:
                slopes[f"{model}/{bounds}"] = {"single": _slope(pts), "batch": _slope(pts_b)}
    if slopes:
        worst = max(max(v["single"], v["batch"]) for v in slopes.values())
        out["growth_exponent"] = {"value": worst, "target": 1.0, "met": bool(worst <= 1.0), "per_set": slopes}
    margin_slopes = {}
    rows = result.get("margins", [])
    for question in ("force_closure", "existence"):
        for key in sorted({(r["model"], r["bounds"]) for r in rows}):
            for way in ("native", "native batch"):
                pts = [
                    (r["contacts"], r[question]["times"].get(way, {}).get("median_s", np.nan))
                    for r in rows
                    if (r["model"], r["bounds"]) == key
                ]
                if len(pts) >= 3:
                    margin_slopes[f"{question} {key[0]}/{key[1]} {way}"] = _slope(pts)
    if margin_slopes:
        worst = max(margin_slopes.values())
        out["margin_growth_exponent"] = {
            "value": worst,
            "target": 1.0,
            "met": bool(worst <= 1.0),
            "per_set": margin_slopes,
        }
    obj = [r["accuracy"]["objective_rel"] for r in sets]
    force = [r["accuracy"]["force_best"] for r in sets]
    obj_f = [v for v in obj if np.isfinite(v)]
    force_f = [v for v in force if np.isfinite(v)]
    out["accuracy_objective_rel_max"] = {
        "value": max(obj_f, default=float("nan")),
        "target": 1e-6,
        "met": bool(obj_f and max(obj_f) <= 1e-6 and len(obj_f) == len(obj)),
    }
    out["accuracy_force_max"] = {
        "value": max(force_f, default=float("nan")),
        "target": 1e-5,
        "met": bool(force_f and max(force_f) <= 1e-5 and len(force_f) == len(force)),
    }
    return out


# ---------------------------------------------------------------------- output


def format_report(result: dict) -> str:
    """The result as Markdown: machine, targets, the MAXDET table, the margin table."""
    mi = result["machine"]
    lines = ["# handgrasp bench", ""]
    blas = mi.get("blas")
    if isinstance(blas, list):
        blas_text = "; ".join(
            f"{b.get('internal_api')} {b.get('version')} ({b.get('num_threads')} threads)" for b in blas
        )
    else:
        blas_text = str(blas)
    lines += [
        f"Machine: {mi['processor']}, {mi['cpu_count']} CPUs, Python {mi['python']}, NumPy {mi['numpy']}, "
        f"BLAS {blas_text}; native kernel `{mi['native_kernel']}` (numba {mi.get('numba')}, "
        f"{mi.get('numba_threads')} threads); cvxpy {mi.get('cvxpy')}, Clarabel {mi.get('clarabel')}, "
        f"ProxSuite {mi.get('proxsuite')}. Run: {'quick' if result['quick'] else 'full'}, "
        f"{result['seconds']:.0f} s.",
        "",
        "Times: median over repeats [25th-75th percentile]; ratio = method / native single solve. "
        "Accuracy against cvxpy + Clarabel at 1e-10: objective relative difference, force difference "
        "relative to max(1, |x|).",
        "",
        "## Targets",
        "",
        "| target | measured | goal | met |",
        "|---|---|---|---|",
    ]
    names = {
        "single_4_contact_box_us": ("native single solve, 4 pcwf contacts with box [us]", "<= 100 (stretch 20)"),
        "batch_4_contact_box_per_s": ("native batched, 4 pcwf contacts with box [problems/s]", ">= 1e5 (stretch 5e5)"),
        "speedup_vs_cvxpy_min": ("speed-up over cvxpy build+solve, worst set <= 12 contacts", ">= 100"),
        "speedup_vs_clarabel_solve_min": ("speed-up over Clarabel's own solve time, worst set <= 12", "> 1"),
        "growth_exponent": ("time ~ contacts^e, worst e (single and batch)", "<= 1"),
        "margin_growth_exponent": ("margins: time ~ contacts^e, worst e (closure, existence; single, batch)", "<= 1"),
        "accuracy_objective_rel_max": ("objective vs cvxpy, worst relative", "<= 1e-6"),
        "accuracy_force_max": ("forces vs cvxpy (closer of Clarabel, SCS), worst", "<= 1e-5"),
    }
    for key, (label, goal) in names.items():
        if key in result["targets"]:
            t = result["targets"][key]
            v = t["value"]
            text = f"{v:.3g}" if isinstance(v, float) else str(v)
            lines.append(f"| {label} | {text} | {goal} | {'yes' if t['met'] else 'no'} |")
    batch_names = [f"native batch {B}" for B in result["config"]["batch_sizes"]]
    cols = ["native", "native warm", "native API", *batch_names, "cvxpy", "cvxpy DPP", "Clarabel solve", "linearized"]
    lines += ["", "## MAXDET, time per problem", ""]
    lines.append(
        "| k | model | bounds | "
        + " | ".join(cols)
        + " | iters | obj diff | force diff (Clarabel) | force diff (best ref) |"
    )
    lines.append("|" + "---|" * (len(cols) + 7))
    for r in result["maxdet"]:
        cells = []
        for c in cols:
            t = r["times"].get(c)
            if t is None:
                cells.append("")
                continue
            cell = fmt_time(t["median_s"])
            if c != "native":
                cell += f" (x{r['ratio_to_native'][c]:.3g})"
            else:
                cell += f" [{fmt_time(t['p25_s'])}-{fmt_time(t['p75_s'])}]"
            cells.append(cell)
        acc = r["accuracy"]
        lines.append(
            f"| {r['contacts']} | {r['model']} | {r['bounds']} | "
            + " | ".join(cells)
            + f" | {r['iterations']:.1f} | {acc['objective_rel']:.1e} | {acc['force']:.1e} | {acc['force_best']:.1e} |"
        )
    if result.get("margins"):
        lines += ["", "## Margins (phase I), time per problem", ""]
        mcols = list(MARGIN_METHODS)
        lines.append("| k | model | bounds | question | " + " | ".join(mcols) + " | margin diff | same yes/no |")
        lines.append("|" + "---|" * (len(mcols) + 6))
        for r in result["margins"]:
            for q in ("force_closure", "existence"):
                d = r[q]
                base = d["times"]["native"]["median_s"]
                cells = []
                for c in mcols:
                    t = d["times"][c]["median_s"]
                    cells.append(fmt_time(t) + ("" if c == "native" else f" (x{t / base:.3g})"))
                lines.append(
                    f"| {r['contacts']} | {r['model']} | {r['bounds']} | {q.replace('_', ' ')} | "
                    + " | ".join(cells)
                    + f" | {d['margin_abs_diff']:.1e} | {'yes' if d['same_answer'] else 'NO'} |"
                )
    if result.get("anchor"):
        lines += _anchor_report(result["anchor"])
    return "\n".join(lines) + "\n"


def _anchor_report(rows: list[dict]) -> list[str]:
    """The generated-code anchor table: time per solve, ratio to native, margin difference."""
    lines = [
        "",
        "## Generated-code anchors (CVXPYgen), time per solve, a new G each call",
        "",
        "Each call a slightly moved grasp (a control loop). Cells: median [x method/native; largest margin "
        "difference to native over the calls]. `one-call`: `check_force_closure` / `check_existence`; "
        "`QOCO/ECOS generated`: CVXPYgen C code called from Python; `qoco Python`: the same parametrized "
        "cvxpy problem re-solved by cvxpy with the qoco package, `qoco solve` qoco's own time in it; "
        "`linearized`: ProxSuite pyramids (a different margin, so a different value). "
        "`native/QOCO gen`: native median over QOCO generated median (above 1: the generated code is faster).",
        "",
        "| grasp | question | " + " | ".join(ANCHOR_METHODS) + " | native/QOCO gen | margin |",
        "|" + "---|" * (len(ANCHOR_METHODS) + 4),
    ]
    notes: dict[str, str] = {}
    for r in rows:
        for q in ("force_closure", "existence"):
            d = r[q]
            cells = []
            for c in ANCHOR_METHODS:
                t = d["times"].get(c)
                if t is None:
                    note = d["notes"].get(c, "n/a")
                    cells.append(note.split(":")[0] if note.startswith("not installed") else note[:60])
                    notes.setdefault(c, note)
                    continue
                cell = fmt_time(t["median_s"])
                if c == "native":
                    cell += f" [{fmt_time(t['p25_s'])}-{fmt_time(t['p75_s'])}]"
                else:
                    diff = d["margin_abs_diff"].get(c)
                    extra = "" if diff is None else ("; n/a" if not np.isfinite(diff) else f"; {diff:.0e}")
                    cell += f" [x{d['ratio_to_native'][c]:.3g}{extra}]"
                cells.append(cell)
            ratio = d["native_over_qoco_generated"]
            lines.append(
                f"| {r['grasp']} | {q.replace('_', ' ')} | "
                + " | ".join(cells)
                + f" | {'n/a' if not np.isfinite(ratio) else f'{ratio:.3g}'} | {d['margin_median']:.4g} |"
            )
    for c, note in notes.items():
        lines.append(f"\n`{c}`: {note}")
    return lines


def plot(result: dict, path: Path) -> Path:
    """Time per problem vs number of contacts, one line per method (log y): pcwf sets."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    biggest = max(result["config"]["batch_sizes"])
    methods = [
        "native",
        "native warm",
        "native API",
        f"native batch {biggest}",
        "cvxpy",
        "cvxpy DPP",
        "Clarabel solve",
        "linearized",
    ]
    for ax, bounds in zip(axes, BOUNDS):
        for method in methods:
            pts = sorted(
                (r["contacts"], r["times"][method]["median_s"])
                for r in result["maxdet"]
                if r["model"] == "pcwf" and r["bounds"] == bounds and method in r["times"]
            )
            if pts:
                ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=method)
        ax.set_yscale("log")
        ax.set_xlabel("contacts (pcwf)")
        ax.set_title(f"MAXDET, {'no bounds' if bounds == 'none' else f'force box +-{BOX:g} N'}")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("time per problem [s]")
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_outputs(result: dict, folder: Path, draw: bool = True) -> list[Path]:
    """``bench.md``, ``bench.json`` (and ``bench.png``) in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    md = folder / "bench.md"
    md.write_text(format_report(result))
    js = folder / "bench.json"
    js.write_text(json.dumps(jsonable(result), indent=1))
    paths = [md, js]
    if draw:
        paths.append(plot(result, folder / "bench.png"))
    return paths


def jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if np.isfinite(v) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value
