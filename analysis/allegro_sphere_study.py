"""The Allegro hand holding spheres: where in the palm it can, how much, and what limits it.

Problem: the Allegro right hand (example-robot-data's URDF, effort limits 15 N m per joint)
closes four soft fingertips (``sfce``, mu = 0.5, mu_t = 5 mm) on a 100 g sphere. Over spheres
of radius 3 to 5 cm at a grid of places in the palm (x = 5-11 cm, z = 3-7 cm): which grasps
does the contact IK reach, which have force closure, what payload can each hold against
gravity with the URDF's effort limits, which joint limit stops it (the dual certificate of
force existence just above the capacity), and what friction coefficient each needs?

Steps: 1. the sweep spec (the example hand grasp document, ``examples/allegro_sphere.yaml``,
without its contact-force box, so that only the joints limit the payload); 2. the sweep
(resumable: run the script again after a kill and it computes only what is missing);
3. reach and force closure; 4. payload and the limiting joints; 5. minimum friction;
6. cross checks by independent routes (closure at mu = 0.5 against the minimum friction;
samples re-analyzed from their hand grasp documents; the capacity bracketed by existence);
7. the report, ``report.md``, with its figures.

Run: ``python analysis/allegro_sphere_study.py [--workers N] [--engine local|serial|dask]
[--scheduler tcp://HOST:PORT] [--out DIR | --update-results]`` (``--quick`` for a small grid).
The results go to ``out/allegro_sphere_study/`` of the current folder, or DIR;
``--update-results`` regenerates the committed ``analysis/results/allegro_sphere_study/``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
RADII = [0.03, 0.035, 0.04, 0.045, 0.05]
FINGERS = ("index", "middle", "ring", "thumb")


def study_spec(quick: bool = False, warm_start: bool = False, collision_margin: bool = True) -> dict:
    """The sweep spec of the study (inline base: the example document without force bounds).

    Each sample's contact IK starts from the document's rough posture (``warm_start: false``):
    the posture, and all that depends on it, is then a function of the sample alone. With warm
    starts the posture is continued from neighbour to neighbour, and the hand's redundancy
    (16 joints, 4 gaps) lets it drift along the chain: step 6 measures by how much. The example's
    contact IK keeps every other link 1 mm off the sphere; ``collision_margin=False`` drops that
    (the IK of the study before collisions were looked at; step 6 compares the two).
    """
    base = yaml.safe_load((ROOT / "examples" / "allegro_sphere.yaml").read_text())
    base.pop("force_bounds", None)  # the joints alone limit the payload
    if not collision_margin:
        base["ik"] = {"collision_margin": None}
    base["description"] = "Allegro right hand, four sfce fingertips on a 100 g sphere, URDF effort limits"
    parameters = {
        "object.radius": RADII[::2] if quick else RADII,
        "object.position[2]": {"from": 0.03, "to": 0.07, "step": 0.02 if quick else 0.01},
        "object.position[0]": {"from": 0.05, "to": 0.11, "step": 0.015 if quick else 0.005},
    }
    return {
        "name": "allegro_sphere_study",
        "description": "Allegro right hand: spheres of radius 3-5 cm at x = 5-11 cm, z = 3-7 cm in the palm",
        "base": base,
        "parameters": parameters,
        "sampling": "grid",
        "contact_ik": {"warm_start": warm_start},
        "analyses": {
            "force_closure": True,
            "optimization": {"wrench": "document", "joint_torques": True},
            "capacity": {"payload": {"direction": "payload", "base": "document", "limiting": True}},
            "min_friction": {"lower": 0.02, "upper": 2.0, "tolerance": 0.002},
            "collisions": {"self": False},  # the links against the sphere (the URDF's boxes of the palm and
            # the thumb's base overlap at rest: self pairs would need an SRDF to be meaningful)
        },
        "chunk_size": 65,
    }


def _column(rows, name):
    return np.array([np.nan if r[name] is None else r[name] for r in rows], dtype=float)


def atlas(rows, path: Path, value: str, title: str, cmap: str = "viridis", fmt: str = "{:.2f}") -> None:
    """One panel per radius: ``value`` over x (across) and z (up); grey: no contact, a cross:
    in contact but no force closure."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    xs = sorted({r["object.position[0]"] for r in rows})
    zs = sorted({r["object.position[2]"] for r in rows})
    radii = sorted({r["object.radius"] for r in rows})
    fig = Figure(figsize=(3.0 * len(radii) + 1.2, 3.4), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(radii), sharey=True, squeeze=False)[0]
    values = _column(rows, value)
    finite = values[np.isfinite(values)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    colors = matplotlib.colormaps[cmap].with_extremes(bad="#d9d9d9")
    image = None
    for ax, radius in zip(axes, radii):
        grid = np.full((len(zs), len(xs)), np.nan)
        for r, v in zip(rows, values):
            if r["object.radius"] == radius:
                grid[zs.index(r["object.position[2]"]), xs.index(r["object.position[0]"])] = v
                if r["status"] == "ok" and not r["force_closure.answer"]:
                    ax.plot(
                        xs.index(r["object.position[0]"]), zs.index(r["object.position[2]"]), "x", color="crimson", ms=5
                    )
        image = ax.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap=colors, vmin=vmin, vmax=vmax)
        ax.set_title(f"r = {radius * 100:.1f} cm", fontsize=9)
        step = max(1, len(xs) // 5)
        ax.set_xticks(range(0, len(xs), step), [f"{x * 100:.1f}" for x in xs[::step]], fontsize=7)
        ax.set_yticks(range(len(zs)), [f"{z * 100:.0f}" for z in zs], fontsize=7)
        ax.set_xlabel("x [cm]", fontsize=8)
    axes[0].set_ylabel("z [cm]", fontsize=8)
    fig.colorbar(image, ax=list(axes), label=value, shrink=0.9)
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, bbox_inches="tight")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--engine", default="local", choices=("local", "serial", "dask"))
    parser.add_argument("--scheduler", default=None)
    parser.add_argument("--quick", action="store_true", help="a small grid (tests)")
    parser.add_argument("--no-progress", dest="progress", action="store_false")
    from handgrasp.files.outputs import add_output_arguments, parsed_output_folder

    add_output_arguments(parser, "allegro_sphere_study")
    args = parser.parse_args(argv)
    out: Path = parsed_output_folder(parser, args, "allegro_sphere_study", "allegro_sphere_study")

    import pyarrow.parquet as pq

    from handgrasp import CapacityProblem, ExistenceProblem, ForceClosureProblem, OptimizationProblem
    from handgrasp.files.hand_document import spec_from_hand_document
    from handgrasp.solvers.native.solver import NativeSolver
    from handgrasp.sweep.driver import run_sweep
    from handgrasp.sweep.plots import plot_sweep
    from handgrasp.sweep.storage import SweepStorageError

    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()

    # 1. the spec ---------------------------------------------------------------------------------
    spec = study_spec(args.quick)
    spec_path = out / "study.yaml"
    text = "# Generated by analysis/allegro_sphere_study.py; run with `handgrasp sweep` too.\n"
    spec_path.write_text(text + yaml.safe_dump(spec, sort_keys=False))

    # 2. the sweep (resumes when the folder holds a part of it) -----------------------------------
    def sweep(path: Path, folder: Path):
        options = dict(workers=args.workers, engine=args.engine, scheduler=args.scheduler, progress=args.progress)
        try:
            return run_sweep(path, folder, **options)
        except SweepStorageError as err:  # results of another version (hand files, handgrasp): start over
            print(f"   {err}: starting over")
            return run_sweep(path, folder, overwrite=True, **options)

    report = sweep(spec_path, out / "sweep")
    print(f"2. {report.summary()}")
    table = pq.read_table(report.table_path)
    rows = table.to_pylist()
    n = len(rows)
    ok = [r for r in rows if r["status"] == "ok"]
    closure = [r for r in ok if r["force_closure.answer"]]

    # 3. reach and force closure ---------------------------------------------------------------------
    by_radius = {}
    for radius in sorted({r["object.radius"] for r in rows}):
        sel = [r for r in rows if r["object.radius"] == radius]
        reach = [r for r in sel if r["status"] == "ok"]
        fc = [r for r in reach if r["force_closure.answer"]]
        best = max(fc, key=lambda r: r["force_closure.margin"]) if fc else None
        by_radius[radius] = (len(sel), len(reach), len(fc), best)
    print(f"3. in contact: {len(ok)} of {n}; force closure: {len(closure)} of {len(ok)} in contact")
    statuses = Counter(r["status"] for r in rows)
    not_fc = [r for r in ok if not r["force_closure.answer"]]
    worst_x = max((r["object.position[0]"] for r in not_fc), default=math.nan)

    # 4. payload --------------------------------------------------------------------------------------
    caps = np.array([r["capacity.payload.answer"] for r in closure], dtype=float)
    limiting = Counter(r["capacity.payload.limiting_bound"] for r in closure if r["capacity.payload.limiting_bound"])
    limiting_joint_finger = Counter()
    finger_of = {}
    from handgrasp.hand.model import load_hand

    hand = load_hand("allegro_right_hand")
    for f in FINGERS:
        for j in hand.finger_joints(f):
            finger_of[j] = f
    for label, count in limiting.items():
        joint = label.split()[0]
        limiting_joint_finger[finger_of.get(joint, joint)] += count
    print(
        f"4. payload on top of the sphere: {np.nanmin(caps):.1f} to {np.nanmax(caps):.1f} kg "
        f"(median {np.nanmedian(caps):.1f}); limited by {limiting.most_common(3)}"
    )

    def at(radius: float, x: float, z: float):
        return next(
            (
                r
                for r in rows
                if math.isclose(r["object.radius"], radius)
                and math.isclose(r["object.position[0]"], x)
                and math.isclose(r["object.position[2]"], z)
            ),
            None,
        )

    example_note = ""
    here, nearer = at(0.04, 0.08, 0.06), at(0.04, 0.07, 0.06)
    if here is not None and nearer is not None and here["status"] == nearer["status"] == "ok":
        example_note = (
            " The example document's grasp (r = 4 cm at x = 8, z = 6 cm) has margin "
            f"{here['force_closure.margin']:.3f}; "
            f"1 cm nearer the palm, at x = 7 cm, {nearer['force_closure.margin']:.3f} "
            f"({'closure' if nearer['force_closure.answer'] else 'no closure'})."
        )
    opt_status = Counter(r["optimization.status"] for r in ok)
    usage_fc = np.array([r["optimization.torque_usage"] for r in closure], dtype=float)
    thumb_failures = sum(1 for r in rows if r["status"] == "ik_failed" and "thumb (gap" in r["error"])
    blocked_by_links = sum(1 for r in rows if r["status"] == "ik_failed" and r.get("ik.blocking"))

    # 5. minimum friction ------------------------------------------------------------------------------
    mus = np.array([r["min_friction.answer"] for r in ok], dtype=float)
    mf_status = Counter(r["min_friction.status"] for r in ok)
    mu_fc = np.array([r["min_friction.answer"] for r in closure], dtype=float)
    mu_nofc = np.array([r["min_friction.answer"] for r in not_fc], dtype=float) if not_fc else np.array([np.nan])
    print(f"5. minimum friction for closure: {np.nanmin(mus):.3f} to {np.nanmax(mus):.3f} ({dict(mf_status)})")

    # 6. cross checks ----------------------------------------------------------------------------------
    mu = 0.5
    tol = spec["analyses"]["min_friction"]["tolerance"]
    agree = sum(
        1
        for r in ok
        if bool(r["force_closure.answer"])
        == (np.isfinite(r["min_friction.answer"]) and r["min_friction.answer"] <= mu + tol)
    )
    print(f"6. closure at mu = 0.5 agrees with mu_min <= 0.5 for {agree} of {len(ok)} samples in contact")
    solver = NativeSolver()
    rng = np.random.default_rng(0)
    picks = [ok[i] for i in rng.choice(len(ok), size=min(6, len(ok)), replace=False)] if ok else []
    base = spec["base"]
    checks = []
    for r in picks:
        doc = dict(base)
        doc["object"] = dict(
            base["object"], radius=r["object.radius"], position=[r["object.position[0]"], 0.0, r["object.position[2]"]]
        )
        doc["posture"] = {j: r[f"q.{j}"] for j in hand.joint_names}
        doc["ik"] = False
        g = spec_from_hand_document(doc, ROOT / "examples")
        fc = solver.force_closure(ForceClosureProblem(g.grasp))
        opt = solver.optimization(OptimizationProblem(g.grasp, g.bounds, g.wrench))
        line = {
            "sample": r["sample"],
            "margin": (r["force_closure.margin"], fc.margin),
            "objective": (r["optimization.answer"], opt.objective),
        }
        if fc.has_force_closure:
            d = np.array([0, 0, 9.81, 0, 0, 0])
            cap = solver.capacity(CapacityProblem(g.grasp, g.bounds, d, g.wrench))
            below = solver.existence(ExistenceProblem(g.grasp, g.bounds, g.wrench + 0.99 * cap.capacity * d))
            above = solver.existence(ExistenceProblem(g.grasp, g.bounds, g.wrench + 1.01 * cap.capacity * d))
            line["capacity"] = (r["capacity.payload.answer"], cap.capacity)
            line["bracket"] = (below.feasible, above.feasible, above.verify_certificate(1e-7))
        checks.append(line)
    warm_spec = study_spec(args.quick, warm_start=True)
    warm_path = out / "study_warm.yaml"
    warm_path.write_text(text + yaml.safe_dump(warm_spec, sort_keys=False))
    warm_report = sweep(warm_path, out / "sweep_warm")
    warm_rows = pq.read_table(warm_report.table_path).to_pylist()
    changed = [
        (r, w)
        for r, w in zip(rows, warm_rows)
        if (r["status"], r["force_closure.answer"]) != (w["status"], w["force_closure.answer"])
    ]
    free_spec = study_spec(args.quick, collision_margin=False)
    free_path = out / "study_no_margin.yaml"
    free_path.write_text(text + yaml.safe_dump(free_spec, sort_keys=False))
    free_report = sweep(free_path, out / "sweep_no_margin")
    free_rows = pq.read_table(free_report.table_path).to_pylist()
    free_ok = [r for r in free_rows if r["status"] == "ok"]
    inside = [r for r in free_ok if r["collisions.depth"] > 0]
    inside_links = Counter(f"{r['collisions.link']} in {r['collisions.other']}" for r in inside)
    depths_inside = np.array([r["collisions.depth"] for r in inside], dtype=float)
    clear_ok = [r for r in ok if r["collisions.depth"] <= -1e-3 + 1e-6]
    lost = [r for r, f in zip(rows, free_rows) if f["status"] == "ok" and r["status"] != "ok"]
    blocked = Counter(
        link.split(" (")[0] for r in lost for link in (r.get("ik.blocking") or "").split(", ") if link
    )
    both = [(r, f) for r, f in zip(rows, free_rows) if r["status"] == f["status"] == "ok"]
    fc_flip = Counter(
        (bool(f["force_closure.answer"]), bool(r["force_closure.answer"]))
        for r, f in both
        if bool(f["force_closure.answer"]) != bool(r["force_closure.answer"])
    )
    margin_change = np.array([r["force_closure.margin"] - f["force_closure.margin"] for r, f in both], dtype=float)
    payload_ratio = np.array(
        [
            r["capacity.payload.answer"] / f["capacity.payload.answer"]
            for r, f in both
            if r["force_closure.answer"] and f["force_closure.answer"] and f["capacity.payload.answer"]
        ],
        dtype=float,
    )
    print(
        f"   without the collision margin: {len(inside)} of {len(free_ok)} samples in contact have a link inside "
        f"the sphere (deepest {np.max(depths_inside, initial=0.0) * 1000:.2f} mm); with it {len(clear_ok)} of "
        f"{len(ok)} keep 1 mm; {len(lost)} samples lost (a link in the way)"
    )
    iters_cold = np.mean([r["ik.iterations"] for r in ok]) if ok else math.nan
    iters_warm = np.mean([w["ik.iterations"] for w in warm_rows if w["status"] == "ok"])
    print(
        f"   warm-started postures (continued along the sweep): {len(changed)} of {n} samples change their "
        f"reach or closure; IK iterations per sample in contact {iters_warm:.1f} (cold {iters_cold:.1f})"
    )
    worst = max(
        (
            abs(a - b) / max(1.0, abs(b))
            for c in checks
            for k in ("margin", "objective", "capacity")
            if k in c
            for a, b in [c[k]]
        ),
        default=0.0,
    )
    brackets = all(c["bracket"][0] and not c["bracket"][1] and c["bracket"][2] for c in checks if "bracket" in c)
    print(
        f"   {len(checks)} samples re-analyzed from their hand grasp documents: largest relative difference "
        f"{worst:.1e}; capacity bracketed by existence (99 % feasible, 101 % infeasible, certificate verified): "
        f"{brackets}"
    )

    # 7. figures and report -------------------------------------------------------------------------
    figures = {}
    atlas(
        rows,
        out / "force_closure_margin.png",
        "force_closure.margin",
        "Force-closure margin t* (grey: the IK cannot reach; x: no closure)",
        cmap="RdYlGn",
    )
    figures["force_closure_margin.png"] = "Force-closure margin over the palm, one panel per radius."
    atlas(rows, out / "payload.png", "capacity.payload.answer", "Payload on top of the sphere [kg], URDF effort limits")
    figures["payload.png"] = "Payload capacity [kg] (beyond the sphere's 100 g) with the URDF's effort limits."
    atlas(
        rows,
        out / "min_friction.png",
        "min_friction.answer",
        "Least friction coefficient for force closure",
        cmap="magma_r",
    )
    figures["min_friction.png"] = "The least friction coefficient (same at every contact) giving force closure."
    atlas(
        rows,
        out / "torque_usage.png",
        "optimization.torque_usage",
        "Largest share of a joint's effort limit, holding the sphere (optimal forces)",
        cmap="cividis",
    )
    figures["torque_usage.png"] = "Joint-torque use holding the sphere's weight with the optimal (MAXDET) forces."
    mid_z = sorted({r["object.position[2]"] for r in rows})[len({r["object.position[2]"] for r in rows}) // 2]
    plot_sweep(
        table,
        x="object.position[0]",
        by="object.radius",
        value="force_closure.margin",
        where=[f"object.position[2]={mid_z}"],
        out=out / "margin_vs_x.png",
        title=f"Force-closure margin along x at z = {mid_z * 100:.0f} cm",
    )
    figures["margin_vs_x.png"] = (
        f"The margin along x at z = {mid_z * 100:.0f} cm, one line per radius (`handgrasp plot`)."
    )
    plot_sweep(
        table,
        x="object.position[0]",
        y="object.radius",
        value="force_closure.answer",
        where=["status=ok"],
        out=out / "closure_share.png",
        title="Share of heights z with force closure (samples in contact)",
    )
    figures["closure_share.png"] = (
        "Share of the heights z with force closure, among the samples in contact (`handgrasp plot`)."
    )

    elapsed = time.perf_counter() - start
    xs = [r["object.position[0]"] for r in rows]
    zs = [r["object.position[2]"] for r in rows]
    top_joint = Counter(r["optimization.torque_joint"] for r in closure).most_common(1)[0][0] if closure else "-"
    md = [
        "# The Allegro hand holding spheres: reach, force closure, payload, friction",
        "",
        "Generated by `python analysis/allegro_sphere_study.py` (the sweep spec is `study.yaml` here; the table "
        "`sweep/results.parquet`, one row per sample). Re-running resumes the sweep and rewrites this report.",
        "",
        "**Setup.** Allegro right hand (example-robot-data URDF), four soft fingertips (`sfce`, mu = 0.5, "
        "mu_t = 5 mm) on a 100 g sphere, gravity -z in the hand's base frame; the example document "
        "`examples/allegro_sphere.yaml` without its contact-force box, so the joints' effort limits (15 N m "
        "each in this URDF) are the only bounds. Spheres of radius "
        f"{', '.join(f'{r * 100:g}' for r in sorted(by_radius))} cm at "
        f"x = {min(xs) * 100:g}-{max(xs) * 100:g} cm, z = {min(zs) * 100:g}-{max(zs) * 100:g} cm "
        f"(y = 0): {n} samples. Each is brought into contact by the contact IK from the document's rough posture "
        "(cold starts; see the last section for warm starts); then force closure, the optimal forces for the "
        "sphere's weight, the payload "
        "capacity along -g (with the bounds that block 1 % more, from the existence certificate), and the least "
        "friction coefficient with closure (bisection on the closure margin).",
        "",
        f"Rows: {dict(statuses)}; the sweep took {report.seconds:.1f} s on {report.engine}"
        f"{f' ({report.workers} workers)' if report.engine != 'serial' else ''} "
        f"({report.computed_chunks} chunks computed, {report.resumed_chunks} found done).",
        "",
        "## Reach and force closure",
        "",
        "| radius [cm] | samples | in contact | force closure | best margin (x, z [cm]) |",
        "|---:|---:|---:|---:|---|",
    ]
    for radius, (total, reach, fc, best) in by_radius.items():
        where = (
            (
                f"{best['force_closure.margin']:.3f} ({best['object.position[0]'] * 100:.1f}, "
                f"{best['object.position[2]'] * 100:.0f})"
            )
            if best
            else "-"
        )
        md.append(f"| {radius * 100:g} | {total} | {reach} | {fc} | {where} |")
    md += [
        "",
        f"The IK does not reach {statuses.get('ik_failed', 0)} samples: in {blocked_by_links} of them a link of "
        "the hand would come within the 1 mm margin of the sphere (see Collisions), in the others a finger cannot "
        f"reach it; the thumb is among the fingers that fall short in {thumb_failures} (the `error` column names the "
        "fingers, their gaps and the links in the way). Of the samples in contact, "
        f"{len(not_fc)} have no force closure"
        + (
            f", at x = {min(r['object.position[0]'] for r in not_fc) * 100:.1f}-{worst_x * 100:.1f} cm and "
            f"z = {min(r['object.position[2]'] for r in not_fc) * 100:.0f}-"
            f"{max(r['object.position[2]'] for r in not_fc) * 100:.0f} cm"
            if not_fc
            else ""
        )
        + f".{example_note}",
        "",
        "![margin](force_closure_margin.png)",
        "",
        "![margin along x](margin_vs_x.png) ![closure share](closure_share.png)",
        "",
        "## Payload and the joints that limit it",
        "",
        f"Among the {len(closure)} grasps with closure the payload (on top of the sphere) ranges from "
        f"{np.nanmin(caps):.1f} to {np.nanmax(caps):.1f} kg, median {np.nanmedian(caps):.1f} kg: the URDF's 15 N m "
        "per joint is far above the real hand's motors, so read these as relative numbers. The bounds that "
        "block 1 % more than the capacity (largest certificate multiplier):",
        "",
        "| limiting bound | grasps |",
        "|---|---:|",
    ]
    md += [f"| {label} | {count} |" for label, count in limiting.most_common(8)]
    md += [
        "",
        "By finger: " + ", ".join(f"{finger} {count}" for finger, count in limiting_joint_finger.most_common()) + ".",
        "",
        "![payload](payload.png)",
        "",
        "Holding the sphere's own weight with the optimal (MAXDET) forces: "
        f"{opt_status.get('optimal', 0)} of the {len(ok)} samples in contact can, {opt_status.get('infeasible', 0)} "
        "cannot (no closure there, and the weight is not among the wrenches they can apply). With closure the "
        f"largest share of a joint's effort limit has median {np.median(usage_fc) * 100:.1f} % "
        f"(most often at {top_joint}); "
        f"it reaches {np.max(usage_fc) * 100:.0f} % next to the closure boundary, where the forces that hold the "
        "sphere grow large (up to 100 N for a 1 N weight).",
        "",
        "![torque use](torque_usage.png)",
        "",
        "## Friction needed",
        "",
        f"The least friction coefficient with closure ranges from {np.nanmin(mus):.3f} to {np.nanmax(mus):.3f} over "
        f"the samples in contact ({mf_status.get('optimal', 0)} found by bisection, {mf_status.get('at_lower', 0)} at "
        f"or below the lower end 0.02, {mf_status.get('not_closable', 0)} without closure even at mu = 2). "
        f"The grasps with closure need at most {np.nanmax(mu_fc):.3f}; those without need "
        f"{np.nanmin(mu_nofc):.3f} to {np.nanmax(mu_nofc):.3f}, more than the fingertips' 0.5.",
        "",
        "![min friction](min_friction.png)",
        "",
        "## Cross checks",
        "",
        f"- Closure at mu = 0.5 agrees with `min_friction <= 0.5` (bisection tolerance {tol}) for {agree} of "
        f"{len(ok)} samples in contact.",
        f"- {len(checks)} random samples re-analyzed from their own hand grasp documents (the posture the sweep "
        "found, `spec_from_hand_document`, single-problem solves): largest relative difference in margin, "
        f"objective and capacity {worst:.1e}.",
        f"- Their capacities are bracketed by force existence (99 % feasible, 101 % infeasible with a verified "
        f"dual certificate): {brackets}.",
        "",
        "## Collisions: links kept out of the sphere",
        "",
        "The contact IK of this study keeps every link of the hand other than the contact fingertips at least 1 mm "
        "from the sphere (`ik: {collision_margin: 0.001}` in the example document; the `collisions` columns give "
        "each sample's deepest link against the sphere). The same sweep without the "
        "margin (`study_no_margin.yaml`, table `sweep_no_margin/results.parquet`), as this study ran before "
        "collisions were looked at:",
        "",
        f"- Without the margin, {len(inside)} of the {len(free_ok)} samples in contact have a link inside the "
        f"sphere (median depth {np.median(depths_inside) * 1000 if inside else 0:.2f} mm, deepest "
        f"{np.max(depths_inside, initial=0.0) * 1000:.2f} mm): "
        + (", ".join(f"{pair} {count}" for pair, count in inside_links.most_common(6)) or "none")
        + ". Those answers were about a hand that cannot exist.",
        f"- With the margin, {len(ok)} samples are in contact ({len(clear_ok)} keep the full 1 mm; the `collisions` "
        f"column says so for each); {len(lost)} that were in contact without it are not: the IK reports the links "
        "in the way ("
        + (", ".join(f"{link} {count}" for link, count in blocked.most_common(6)) or "none")
        + ").",
        f"- Of the {len(both)} samples in contact both ways, force closure changes in "
        f"{sum(fc_flip.values())} (" + ", ".join(
            f"{'yes' if a else 'no'} -> {'yes' if b else 'no'}: {c}" for (a, b), c in fc_flip.most_common()
        ) + "); the margin changes by "
        f"{np.median(margin_change) if both else 0:+.3f} in the median (from {np.min(margin_change, initial=0):+.3f} "
        f"to {np.max(margin_change, initial=0):+.3f}): kept off the sphere, the fingers touch it at other points "
        "of their tip spheres, so the contact normals turn. The payload of the grasps with closure both ways is "
        f"{np.median(payload_ratio) if payload_ratio.size else float('nan'):.2f} times the old one in the median.",
        "",
        "## Warm starts move the posture",
        "",
        "The same sweep with the contact IK warm-started from the nearest sample done in its chunk "
        f"(`study_warm.yaml`, table `sweep_warm/results.parquet`) needs {iters_warm:.1f} IK iterations per sample "
        f"in contact instead of {iters_cold:.1f}, but {len(changed)} of {n} samples change their reach or closure "
        "answer: the hand has 16 joints for 4 gap constraints, so the IK's solution depends on where it starts, "
        "and a posture continued from neighbour to neighbour drifts away from the one the rough posture leads to. "
        "The tables above use cold starts (each sample from the document's posture), so that each answer is a "
        "function of its sample alone; warm starts are the fast choice when the sweep follows one grasp as the "
        "object moves.",
        "",
        f"Report written in {elapsed:.1f} s.",
        "",
    ]
    (out / "report.md").write_text("\n".join(md))
    print(f"7. report: {out / 'report.md'} with {len(figures)} figures")
    return 0


if __name__ == "__main__":
    sys.exit(main())
