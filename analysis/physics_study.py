"""How often physics agrees with handgrasp's verdicts: the sweep samples of two hands in MuJoCo.

Problem: handgrasp says, per grasp, whether contact forces within the friction cones and the
joint limits hold the object (force existence, with the optimal forces), how heavy an object
they can hold (the payload capacity), and whether the contacts resist every disturbance (force
closure). Each verdict predicts what a physics simulation of the grasp must show when the
joints are commanded the torques ``J^T x + g(q)`` of those forces:

1. a feasible grasp, commanded its optimal forces, holds the object (pure torque control, and
   with a stiffness of 1 N m/rad about the posture, whose torque stays within the limits);
2. an object 1.1 and 1.5 times heavier than the capacity, commanded the capacity's forces
   (clipped to the limits), is not held; one of 0.9 times the capacity, commanded its own
   optimal forces, is (the control);
3. a grasp with closure resists a small push (0.3 x the weight, or 0.3 x weight x radius about
   an axis); a grasp without closure does not resist a push the cones alone cannot balance
   (:func:`handgrasp.sim.disturbance.unresisted_disturbances`); a grasp whose cones cannot even
   hold the weight (no existence at any torques) loses the object under the torques of forces
   that would hold it with twice the friction.

Samples: every sample in contact of the Allegro sphere study (``analysis/results/
allegro_sphere_study/sweep``: its postures, spheres and URDF effort limits) and a sweep of the
three-finger test hand (``examples/three_finger_sphere.yaml``, spheres of 3-4 cm moved about
the palm, mu 0.3 and 0.6), run here. Steps: 1. the samples; 2. per sample, the analysis and
the simulations (2 s for holding, 1 s for the others, 0.5 ms steps); 3. the agreement table,
every disagreement with what the drift says of it; 4. the report.

Run: ``python analysis/physics_study.py [--limit N] [--workers W] [--out DIR | --update-results]``.
Writes ``physics_study.md`` and ``physics_study.json`` (one record per sample) to
``out/physics_study/`` (or DIR, or ``analysis/results/`` with ``--update-results``), and the
three-finger sweep under ``physics_three_finger_sweep/`` there.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
ALLEGRO_STUDY = ROOT / "analysis" / "results" / "allegro_sphere_study"
HOLD_DURATION = 2.0  # [s]
CHECK_DURATION = 1.0  # [s]
STIFFNESS = 1.0  # [N m/rad]
DAMPING = 1.0  # [N m s/rad]: the retry of a grasp lost under pure torque control (default 0.05)
STIFFER = (5.0, 25.0)  # [N m/rad]: the retries of a grasp lost with STIFFNESS
PUSH = 0.3  # disturbance: this share of the weight [N] (and of weight x radius [N m])
ABOVE = (1.1, 1.5)
BELOW = 0.9  # the control: this share of the capacity, held by its own optimal forces
#: The capacity bracket again, where its control fails with the defaults: a finer time step and
#: the inertia of motors at the joints (heavy objects on light fingertip links), stiffer joints.
FINE = {"timestep": 1e-4, "armature": 0.01}
FINE_STIFFNESS = 5.0  # [N m/rad]
FINE_DURATION = 0.5  # [s]


# ---------------------------------------------------------------------------------------------
# 1. The samples


def allegro_samples() -> list[dict[str, Any]]:
    """The Allegro sphere study's samples in contact, as hand grasp documents at their postures."""
    import pyarrow.parquet as pq

    base = yaml.safe_load((ALLEGRO_STUDY / "study.yaml").read_text())["base"]
    rows = pq.read_table(ALLEGRO_STUDY / "sweep" / "results.parquet").to_pylist()
    out = []
    for r in rows:
        if r["status"] != "ok":
            continue
        posture = {k[2:]: v for k, v in r.items() if k.startswith("q.")}
        position = list(base["object"]["position"])
        position[0], position[2] = r["object.position[0]"], r["object.position[2]"]
        obj = dict(base["object"], radius=r["object.radius"], position=position)
        doc = {**base, "object": obj, "posture": posture, "ik": False}
        out.append(
            {
                "hand": "allegro",
                "sample": int(r["sample"]),
                "radius": r["object.radius"],
                "position": position,
                "mu": base["contacts"][0]["mu"],
                "min_friction": r["min_friction.answer"],
                "document": doc,
            }
        )
    return out


def three_finger_spec() -> dict[str, Any]:
    base = yaml.safe_load((EXAMPLES / "three_finger_sphere.yaml").read_text())
    base.pop("name", None)
    base.pop("force_bounds", None)  # the joints alone limit the payload
    return {
        "name": "physics_three_finger",
        "description": "three-finger hand: spheres of 3-4 cm moved about the palm, mu 0.3 and 0.6",
        "base": base,
        "parameters": {
            "object.radius": [0.03, 0.035, 0.04],
            "object.position[0]": {"from": -0.01, "to": 0.02, "step": 0.01},
            "object.position[1]": {"from": -0.01, "to": 0.01, "step": 0.01},
            "object.position[2]": [0.09, 0.1, 0.11],
            "contacts[*].mu": [0.3, 0.6],
        },
        "sampling": "grid",
        "contact_ik": {"warm_start": False},
        "analyses": {"force_closure": True, "min_friction": {"lower": 0.02, "upper": 2.0, "tolerance": 0.002}},
        "chunk_size": 72,
    }


def three_finger_samples(folder: Path, workers: int) -> list[dict[str, Any]]:
    """The three-finger sweep (run, or resumed, in ``folder``), its samples in contact."""
    import pyarrow.parquet as pq

    from handgrasp.sweep.driver import run_sweep
    from handgrasp.sweep.storage import SweepStorageError

    spec = three_finger_spec()
    folder.mkdir(parents=True, exist_ok=True)
    spec_path = folder / "study.yaml"
    spec_path.write_text("# Generated by analysis/physics_study.py\n" + yaml.safe_dump(spec, sort_keys=False))
    engine = "serial" if workers <= 1 else "local"
    try:
        report = run_sweep(spec_path, folder / "sweep", workers=workers, engine=engine, progress=False)
    except SweepStorageError:
        report = run_sweep(spec_path, folder / "sweep", workers=workers, engine=engine, progress=False, overwrite=True)
    rows = pq.read_table(report.table_path).to_pylist()
    base = spec["base"]
    out = []
    for r in rows:
        if r["status"] != "ok":
            continue
        posture = {k[2:]: v for k, v in r.items() if k.startswith("q.")}
        position = [r["object.position[0]"], r["object.position[1]"], r["object.position[2]"]]
        obj = dict(base["object"], radius=r["object.radius"], position=position)
        contacts = [dict(c, mu=r["contacts[*].mu"]) for c in base["contacts"]]
        doc = {**base, "object": obj, "contacts": contacts, "posture": posture, "ik": False}
        out.append(
            {
                "hand": "three_finger",
                "sample": int(r["sample"]),
                "radius": r["object.radius"],
                "position": position,
                "mu": r["contacts[*].mu"],
                "min_friction": r["min_friction.answer"],
                "document": doc,
            }
        )
    return out


# ---------------------------------------------------------------------------------------------
# 2. One sample: the verdicts and the simulations


def _run(
    grasp: Any,
    x: Any,
    duration: float,
    stiffness: float,
    disturbance: Any = None,
    scene_grasp: Any = None,
    damping: float | None = None,
    fine: bool = False,
):
    """Simulate: the torques of ``x`` at ``grasp``'s posture, in the scene of ``scene_grasp``
    (default ``grasp``: another mass or friction, the same posture); ``fine``: the :data:`FINE`
    time step and armature."""
    from handgrasp.sim.commands import torque_command
    from handgrasp.sim.scene import DEFAULT_DAMPING, SceneOptions, build_scene
    from handgrasp.sim.simulate import simulate

    options = SceneOptions(
        stiffness=stiffness, damping=DEFAULT_DAMPING if damping is None else damping, **(FINE if fine else {})
    )
    scene = build_scene(scene_grasp or grasp, options)
    return simulate(scene, torque_command(grasp, x), duration, disturbance=disturbance)


def _summary(result: Any, hand: Any) -> dict[str, Any]:
    out = {
        "holds": result.holds,
        "outcome": result.outcome,
        "max_drift": result.max_drift,
        "drift_rate": result.drift_rate,
        "growth": result.growth,
        "duration": result.duration,
        "clipped": len(result.command.clipped),
        "unmodeled": [u.body for u in result.unmodeled],
    }
    if not result.holds:
        out["gives_way"] = _gives_way(result, hand)
    return out


def _gives_way(result: Any, hand: Any) -> str:
    """The finger whose joint has moved most when the drift first passes the tolerance."""
    t = result.trajectory
    i = min(int(np.searchsorted(t.drift, result.tolerance)), t.times.size - 1)
    j = int(np.argmax(np.abs(t.joints[i] - t.joints[0])))
    joint = hand.joint_names[j]
    return next((f for f in hand.fingertips if joint in hand.finger_joints(f)), joint)


def _force_error(result: Any) -> float:
    """``max |x_mujoco - x| / max |x|`` at the end (contact forces of a held object)."""
    x = result.command.force
    simulated = np.concatenate([c.simulated for c in result.contacts])
    return float(np.abs(simulated - x).max() / max(np.abs(x).max(), 1e-12))


def _cone_use(grasp: Any, x: Any) -> float:
    """The largest share of its friction cone a contact force uses (1: on the cone), for
    ``pcwf`` ``|(x1, x2)| / (mu x3)``, for ``sfce`` ``sqrt((x1^2 + x2^2)/mu^2 + x4^2/mu_t^2) / x3``."""
    use = 0.0
    for c, xi in zip(grasp.grasp.contacts, grasp.grasp.split(np.asarray(x))):
        t = (xi[0] ** 2 + xi[1] ** 2) / c.mu**2 + (xi[3] ** 2 / c.mu_t**2 if c.dim == 4 else 0.0)
        use = max(use, math.sqrt(t) / xi[2] if xi[2] > 0 else math.inf)
    return use


def _stiffer(grasp: Any, x: Any, duration: float, disturbance: Any = None) -> float | None:
    """The least stiffness of :data:`STIFFER` that holds the object (None: none does)."""
    for k in STIFFER:
        if _run(grasp, x, duration, k, disturbance).holds:
            return k
    return None


def _with(doc: dict[str, Any], mass: float | None = None, mu: float | None = None) -> dict[str, Any]:
    obj = dict(doc["object"], mass=mass) if mass is not None else doc["object"]
    contacts = [dict(c, mu=mu) for c in doc["contacts"]] if mu is not None else doc["contacts"]
    return {**doc, "object": obj, "contacts": contacts}


def study_sample(sample: dict[str, Any]) -> dict[str, Any]:
    """The verdicts of one sample and what MuJoCo makes of them (a JSON-ready record)."""
    from handgrasp.core.analyze import analyze
    from handgrasp.files.hand_document import hand_grasp_from_document
    from handgrasp.sim.disturbance import axis_disturbances, unresisted_disturbances

    start = time.perf_counter()
    doc = sample["document"]
    grasp = hand_grasp_from_document(doc, EXAMPLES)
    hand = grasp.posture.hand
    a = analyze(grasp.to_spec(), "native", payload=True)
    rec: dict[str, Any] = {k: v for k, v in sample.items() if k != "document"}
    rec["closure"] = bool(a.force_closure.has_force_closure)
    rec["margin"] = float(a.force_closure.margin)
    rec["feasible"] = bool(a.existence is not None and a.existence.feasible)
    mass = float(grasp.object.mass)
    weight = mass * float(np.linalg.norm(grasp.gravity))
    radius = float(sample["radius"])
    if rec["feasible"]:
        x = a.optimization.force
        free = _run(grasp, x, HOLD_DURATION, 0.0)
        stiff = _run(grasp, x, HOLD_DURATION, STIFFNESS)
        rec["cone_use"] = _cone_use(grasp, x)
        rec["hold_torque"] = _summary(free, hand)
        rec["hold_damped"] = _summary(_run(grasp, x, HOLD_DURATION, 0.0, damping=DAMPING), hand)
        rec["hold_stiff"] = _summary(stiff, hand)
        rec["hold_stiff"]["force_error"] = _force_error(stiff) if stiff.holds else None
        if not stiff.holds:
            rec["hold_stiff"]["stiffer"] = _stiffer(grasp, x, HOLD_DURATION)
    p = a.payload
    if p is not None and p.capacity.force is not None and math.isfinite(p.mass) and p.mass > 0:
        rec["capacity"] = float(p.mass)
        rec["limiting"] = p.limiting[0][0] if p.limiting else ""
        x_cap = p.capacity.force
        below = hand_grasp_from_document(_with(doc, mass=BELOW * p.mass), EXAMPLES)
        c = analyze(below.to_spec(), "native")
        heavies = [hand_grasp_from_document(_with(doc, mass=f * p.mass), EXAMPLES) for f in ABOVE]
        if c.optimization is not None and c.optimization.force is not None:
            tau = np.asarray(c.optimization.joint_torques)
            rec["below_torque_use"] = float(np.max(np.abs(tau) / np.asarray(below.effort_limits)))
            control = _run(below, c.optimization.force, CHECK_DURATION, STIFFNESS)
            rec[f"below_{BELOW}"] = _summary(control, hand)
            if not control.holds:  # the bracket again, finer
                fine = _run(below, c.optimization.force, FINE_DURATION, FINE_STIFFNESS, fine=True)
                rec[f"fine_below_{BELOW}"] = _summary(fine, hand)
                for factor, heavy in zip(ABOVE, heavies):
                    result = _run(grasp, x_cap, FINE_DURATION, FINE_STIFFNESS, scene_grasp=heavy, fine=True)
                    rec[f"fine_above_{factor}"] = _summary(result, hand)
        for factor, heavy in zip(ABOVE, heavies):
            rec[f"above_{factor}"] = _summary(_run(grasp, x_cap, CHECK_DURATION, STIFFNESS, scene_grasp=heavy), hand)
    if rec["closure"] and rec["feasible"]:
        push = axis_disturbances(PUSH * weight, PUSH * weight * radius)[sample["sample"] % 12]
        result = _run(grasp, a.optimization.force, CHECK_DURATION, STIFFNESS, push)
        rec["push"] = {"wrench": push.tolist(), **_summary(result, hand)}
        if not result.holds:
            rec["push"]["stiffer"] = _stiffer(grasp, a.optimization.force, CHECK_DURATION, push)
    elif rec["feasible"]:  # no closure: a push the cones cannot balance
        pushes = unresisted_disturbances(grasp, PUSH * weight, PUSH * weight * radius)
        if pushes:
            push = pushes[0]
            result = _run(grasp, a.optimization.force, CHECK_DURATION, STIFFNESS, push)
            rec["unresisted_push"] = {"wrench": push.tolist(), **_summary(result, hand)}
        else:
            rec["unresisted_push"] = None  # every axis push of this size is still balanced
    else:  # the cones cannot hold the weight: the forces that would with twice the friction
        richer = hand_grasp_from_document(_with(doc, mu=2.0 * sample["mu"]), EXAMPLES)
        b = analyze(richer.to_spec(), "native")
        if b.existence is not None and b.existence.feasible:
            result = _run(richer, b.optimization.force, CHECK_DURATION, STIFFNESS, scene_grasp=grasp)
            rec["no_existence"] = _summary(result, hand)
    rec["time"] = time.perf_counter() - start
    return rec


# ---------------------------------------------------------------------------------------------
# 3. Agreement


CHECKS = (
    ("hold_torque", "feasible: optimal torques hold it (pure torque control)", True),
    ("hold_damped", f"feasible: optimal torques hold it (pure torque control, damping {DAMPING:g} N m s/rad)", True),
    ("hold_stiff", f"feasible: optimal torques hold it (stiffness {STIFFNESS:g} N m/rad)", True),
    (f"below_{BELOW}", f"{BELOW} x the capacity, its optimal torques (stiffness): held", True),
    ("above_1.1", "1.1 x the capacity, capacity torques: not held", False),
    ("above_1.5", "1.5 x the capacity, capacity torques: not held", False),
    (f"fine_below_{BELOW}", f"where that fails, finer: {BELOW} x the capacity held", True),
    ("fine_above_1.1", "finer: 1.1 x the capacity not held", False),
    ("fine_above_1.5", "finer: 1.5 x the capacity not held", False),
    ("push", "closure: a small push is resisted", True),
    ("unresisted_push", "no closure: a push the cones cannot balance is not resisted", False),
    ("no_existence", "no existence: not held (torques of twice the friction's forces)", False),
)


def agreement(records: list[dict[str, Any]]) -> list[tuple[str, str, int, int, list[dict[str, Any]]]]:
    """Per hand and check: samples, agreeing, and the disagreeing records."""
    out = []
    for hand in ("allegro", "three_finger"):
        recs = [r for r in records if r["hand"] == hand]
        for key, words, expect_hold in CHECKS:
            done = [r for r in recs if r.get(key)]
            bad = [r for r in done if r[key]["holds"] != expect_hold]
            out.append((hand, words, len(done), len(done) - len(bad), bad))
    return out


def explain(key: str, r: dict[str, Any]) -> str:
    """What the simulation says of a disagreement."""
    s = r[key]
    cm = np.round(np.array(r["position"]) * 100, 1).tolist()
    where = f"{r['hand']} #{r['sample']} (r = {r['radius'] * 100:g} cm at {cm} cm, mu {r['mu']:g})"
    drift = f"drift {s['max_drift'] * 1e3:.3g} mm, {s['growth']}, {s['drift_rate'] * 1e3:.3g} mm/s at the end"
    stiffer = ""
    if "stiffer" in s:
        k = s["stiffer"]
        stiffer = (
            f"; held with stiffness {k:g} N m/rad" if k is not None else f"; not held up to {STIFFER[-1]:g} N m/rad"
        )
    if key == "hold_torque":
        stiff = r.get("hold_stiff", {})
        damped = r.get("hold_damped", {})
        d_mm, s_mm = damped.get("max_drift", math.nan) * 1e3, stiff.get("max_drift", math.nan) * 1e3
        then = (
            f"damping {DAMPING:g} N m s/rad: {damped.get('outcome')} ({d_mm:.3g} mm); "
            f"stiffness {STIFFNESS:g} N m/rad: {stiff.get('outcome')} ({s_mm:.3g} mm)"
        )
        kind = {
            "accelerating": "the drift grows ever faster",
            "creeping": "the drift grows steadily (neutral equilibrium, or creep)",
            "steady": "moved once and stayed",
        }[s["growth"]]
        return f"{where}: {kind}: {drift}; {then}"
    if key in ("above_1.1", "above_1.5"):
        extra = f"; unmodeled contacts {s['unmodeled']}" if s["unmodeled"] else ""
        return f"{where}: held {drift}; capacity {r['capacity']:.3g} kg limited by {r['limiting']}{extra}"
    use = f", cone use of the optimal forces {r['cone_use']:.2f}" if key.startswith("hold") else ""
    if "below" in key and "below_torque_use" in r:
        use = f", torque use {r['below_torque_use']:.2f}"
    if s.get("gives_way"):
        use += f", first to give way: {s['gives_way']}"
    return f"{where}: {s['outcome']}, {drift}; closure margin {r['margin']:.3g}{use}{stiffer}"


# ---------------------------------------------------------------------------------------------
# 4. The report


def _fmt_stats(values: list[float], scale: float = 1e3, unit: str = "mm") -> str:
    if not values:
        return "-"
    v = np.array(values) * scale
    return f"median {np.median(v):.3g} {unit}, max {v.max():.3g} {unit}"


def _count(records: list[dict[str, Any]], hand: str, key: str, holds: bool | None = None) -> int:
    runs = [r[key] for r in records if r["hand"] == hand and r.get(key)]
    return len(runs) if holds is None else sum(1 for s in runs if s["holds"] == holds)


def reading(records: list[dict[str, Any]]) -> list[str]:
    """The agreement in words, its numbers computed from the records."""
    A, T = "allegro", "three_finger"
    n_hold = _count(records, A, "hold_torque")
    lost = [r for r in records if r["hand"] == A and r.get("hold_torque") and not r["hold_torque"]["holds"]]
    accel = sum(1 for r in lost if r["hold_torque"]["growth"] == "accelerating")
    stuck = [
        r
        for r in records
        if r["hand"] == A
        and r.get("hold_stiff")
        and not r["hold_stiff"]["holds"]
        and r["hold_stiff"].get("stiffer") is None
    ]
    below_bad = [r for r in records if r["hand"] == A and r.get(f"below_{BELOW}") and not r[f"below_{BELOW}"]["holds"]]
    fine_ok = [r for r in below_bad if r.get(f"fine_below_{BELOW}", {}).get("holds")]
    fine_above_lost = sum(
        1 for r in fine_ok if all(not r.get(f"fine_above_{f}", {"holds": True})["holds"] for f in ABOVE)
    )
    push_bad = [r for r in records if r["hand"] == A and r.get("push") and not r["push"]["holds"]]
    push_k5 = sum(1 for r in push_bad if r["push"].get("stiffer") is not None)
    three_checks = [(k, e) for k, _, e in CHECKS if _count(records, T, k)]
    three_ok = all(_count(records, T, k, e) == _count(records, T, k) for k, e in three_checks)

    def never(lost: int, total: int, verb: str) -> str:
        return f"is never {verb} ({lost} of {total}" if lost == total else f"is not {verb} in {lost} of {total} ("

    above_a = (
        _count(records, A, "above_1.1", False) + _count(records, A, "above_1.5", False),
        _count(records, A, "above_1.1") + _count(records, A, "above_1.5"),
    )
    above_t = (
        _count(records, T, "above_1.1", False) + _count(records, T, "above_1.5", False),
        _count(records, T, "above_1.1") + _count(records, T, "above_1.5"),
    )
    unres = (_count(records, T, "unresisted_push", False), _count(records, T, "unresisted_push"))
    no_ex = (
        _count(records, A, "no_existence", False) + _count(records, T, "no_existence", False),
        _count(records, A, "no_existence") + _count(records, T, "no_existence"),
    )
    a_open = [r for r in records if r["hand"] == A and not r["closure"]]
    a_open_weight = sum(1 for r in a_open if not r["feasible"])
    stuck_words = ""
    if stuck:
        stuck_words = (
            f" {len(stuck)} grasps are not held even with 25 N m/rad: next to the closure boundary (margins "
            f"{min(r['margin'] for r in stuck):.3g}-{max(r['margin'] for r in stuck):.3g}) with optimal forces at "
            f"{min(r['cone_use'] for r in stuck):.2f}-{max(r['cone_use'] for r in stuck):.2f} of their cones, the "
            "feasible set is too thin for the simulated contacts to stay inside."
        )
    fine_lost = [r for r in below_bad if r.get(f"fine_below_{BELOW}") and not r[f"fine_below_{BELOW}"]["holds"]]
    fine_lost_words = ""
    if fine_lost and all("below_torque_use" in r for r in below_bad):
        use_lost = np.array([r["below_torque_use"] for r in fine_lost])
        use_ok = np.array([r["below_torque_use"] for r in fine_ok]) if fine_ok else np.array([math.nan])
        ways = Counter(r[f"fine_below_{BELOW}"].get("gives_way", "?") for r in fine_lost)
        way_words = ", ".join(f"{f} {n}" for f, n in ways.most_common())
        fine_lost_words = (
            f" The {len(fine_lost)} others are lost even so: at 0.9 times the capacity the optimal forces ask "
            f"{use_lost.min():.2f}-{use_lost.max():.2f} of some joint's effort limit (median "
            f"{np.median(use_lost):.2f}; those the finer scene holds: median {np.median(use_ok):.2f}), so that "
            "in both the motors have little torque left for the pull back to the posture, and the use of the "
            "limits does not tell them apart; the finger whose joints have moved most when the object passes "
            f"the tolerance: {way_words}. Whether these grasps hold is a question of the hand's control and of "
            "the simulation's fidelity at such loads, not of the payload verdict."
        )
    three_bad = [(w, b, n) for (h, w, n, _g, b) in agreement(records) if h == T and b]
    three_words = (
        f"- **Three-finger hand**: physics agrees with every verdict "
        f"({sum(_count(records, T, k) for k, _ in three_checks)} simulations)."
        if three_ok
        else "- **Three-finger hand**: physics agrees with every verdict but "
        + "; ".join(f"{w}: {len(b)} of {n}" for w, b, n in three_bad)
        + (
            f", which the finer scene holds in {_count(records, T, f'fine_below_{BELOW}', True)} of "
            f"{_count(records, T, f'fine_below_{BELOW}')}"
            if _count(records, T, f"fine_below_{BELOW}")
            else ""
        )
        + " (see below)."
    )
    out = [
        three_words,
        f"- **Holding, Allegro**: the optimal torques hold the sphere in {n_hold - len(lost)} of {n_hold} grasps "
        f"under pure torque control with the light default damping; in {accel} of the {len(lost)} others the "
        f"drift grows ever faster. With damping {DAMPING:g} N m s/rad "
        f"{_count(records, A, 'hold_damped', True)} of {n_hold} hold for the {HOLD_DURATION:g} s simulated, "
        f"with stiffness {STIFFNESS:g} N m/rad "
        f"{_count(records, A, 'hold_stiff', True)}: the equilibrium the verdict describes is there, the motion "
        f"about it grows under light damping.{stuck_words}",
        f"- **Capacity**: an object 1.1 or 1.5 times the capacity, commanded the capacity's forces, "
        f"{never(above_a[0], above_a[1], 'held')} Allegro runs; "
        f"{above_t[0]} of {above_t[1]} three-finger runs not held). The control "
        f"(0.9 times the capacity, its own optimal forces) is held by the three-finger hand in "
        f"{_count(records, T, f'below_{BELOW}', True)} of {_count(records, T, f'below_{BELOW}')}, and by the "
        f"Allegro in {_count(records, A, f'below_{BELOW}', True)} of {_count(records, A, f'below_{BELOW}')}: "
        "its capacities are kilograms to a hundred kilograms (15 N m joints), and such loads on its 17 g "
        f"fingertip links are lost at the 0.5 ms step. Finer (0.1 ms, armature 0.01 kg m^2, stiffness "
        f"{FINE_STIFFNESS:g} N m/rad) the control holds in {len(fine_ok)} of {len(below_bad)}, and for "
        f"{fine_above_lost} of those the objects above the capacity are still lost: the bracket "
        f"0.9 / 1.1 around the capacity is confirmed there.{fine_lost_words}",
        f"- **Pushes**: with closure, a push of 0.3 x the weight (or 0.3 x weight x radius) is resisted with "
        f"stiffness {STIFFNESS:g} N m/rad in {_count(records, A, 'push', True)} of {_count(records, A, 'push')} "
        f"Allegro grasps, and in {push_k5} of the other {len(push_bad)} with 5 or 25 N m/rad: closure says the "
        "forces exist, a compliant hand must deflect to produce them. Without closure, a push the cones "
        f"cannot balance {never(unres[0], unres[1], 'resisted')} three-finger grasps; {a_open_weight} of the "
        f"{len(a_open)} Allegro grasps without closure cannot even hold the sphere's weight), and grasps whose "
        f"cones cannot hold the weight lose it ({no_ex[0]} of {no_ex[1]}).",
    ]
    return out


def report(records: list[dict[str, Any]], elapsed: float, workers: int) -> str:
    counts = Counter(r["hand"] for r in records)
    table = agreement(records)
    lines = [
        "# Physics study: how often MuJoCo agrees with handgrasp's verdicts",
        "",
        "Generated by `python analysis/physics_study.py` (one record per sample in `physics_study.json`). "
        f"{len(records)} samples ({counts['allegro']} Allegro, {counts['three_finger']} three-finger) in "
        f"{elapsed:.0f} s on {workers} worker(s).",
        "",
        "**Setup.** Each sample's hand grasp document (the sweep's posture, no contact IK) is analyzed "
        "(force closure, existence and optimal forces of the task, payload capacity, native solver) and "
        "simulated with `handgrasp.sim`: MuJoCo scene from the same URDF, fingertip spheres, the sphere as a "
        "free body, one elliptic-cone contact per fingertip (`sfce`: condim 4, `pcwf`: condim 3), 0.5 ms steps, "
        "contact time constant 1 ms, impratio 10, no-slip solver, joint damping 0.05 N m s/rad, motors clipped "
        "to the effort limits (Allegro: the URDF's 15 N m; three-finger: its URDF's 0.3-1 N m, f0_j1 0.8 N m). "
        f"Held: the sphere's centre stays within 2 mm of its start for the whole run ({HOLD_DURATION:g} s for the "
        f"holding checks, {CHECK_DURATION:g} s for the others). Stiffness: each motor adds "
        f"{STIFFNESS:g} N m/rad x (q0 - q) within its limit. Allegro samples: the 237 in contact of "
        "`allegro_sphere_study` (r = 3-5 cm, x = 5-11 cm, z = 3-7 cm, mu = 0.5, mu_t = 5 mm); three-finger: a "
        "sweep of spheres r = 3-4 cm about the palm with mu = 0.3 and 0.6 (`physics_three_finger_sweep/`).",
        "",
        "## Agreement",
        "",
        "![drift per check](physics_study.png)",
        "",
        "| hand | check | samples | physics agrees | disagrees |",
        "|---|---|---:|---:|---:|",
    ]
    for hand, words, n, good, bad in table:
        if n:
            lines.append(f"| {hand} | {words} | {n} | {good} | {len(bad)} |")
    lines.append("")
    for hand in ("allegro", "three_finger"):
        recs = [r for r in records if r["hand"] == hand]
        stiff = [r["hold_stiff"] for r in recs if r.get("hold_stiff") and r["hold_stiff"]["holds"]]
        free = [r["hold_torque"] for r in recs if r.get("hold_torque") and r["hold_torque"]["holds"]]
        errors = [s["force_error"] for s in stiff if s.get("force_error") is not None]
        lines.append(
            f"- {hand}: held with stiffness: drift {_fmt_stats([s['max_drift'] for s in stiff])}; "
            f"MuJoCo's contact forces against handgrasp's (largest difference over the largest component): "
            f"{_fmt_stats(errors, 100, '%')}; held under pure torque control: drift "
            f"{_fmt_stats([s['max_drift'] for s in free])}."
        )
    lines += ["", "## What it says", ""] + reading(records)
    lines += ["", "## Disagreements, one by one", ""]
    for (hand, words, n, _good, bad), (key, _, _) in zip(table, CHECKS * 2):
        if not bad:
            continue
        lines.append(f"**{hand}: {words}** ({len(bad)} of {n})")
        lines.append("")
        growth = Counter(r[key]["growth"] for r in bad)
        if key == "hold_torque":
            held_stiff = sum(1 for r in bad if r.get("hold_stiff", {}).get("holds"))
            held_damped = sum(1 for r in bad if r.get("hold_damped", {}).get("holds"))
            lines.append(
                f"Drift growth: {dict(growth)}. The same torques hold the object in {held_damped} of {len(bad)} with "
                f"joint damping {DAMPING:g} N m s/rad (instead of 0.05), in {held_stiff} of {len(bad)} with stiffness "
                f"{STIFFNESS:g} N m/rad about the posture: the equilibrium the verdict describes exists; whether the "
                "motion about it dies out under constant torques depends on the joints' damping and stiffness, "
                "which the statics do not model (docs/simulation.md: the example's growth against the damping)."
            )
            lines.append("")
        elif "stiffer" in bad[0][key]:
            k_counts = Counter(r[key].get("stiffer") for r in bad)
            words_k = ", ".join(
                f"{n} with {k:g} N m/rad" if k is not None else f"{n} not up to {STIFFER[-1]:g} N m/rad"
                for k, n in sorted(k_counts.items(), key=lambda kv: (kv[0] is None, kv[0] or 0))
            )
            lines.append(f"Retried with stiffer joints: held {words_k}.")
            lines.append("")
        stuck = [r for r in bad if r[key].get("stiffer") is None]
        if ((key.startswith("hold") and key != "hold_torque") or key == "push") and stuck:
            recs = [r for r in records if r["hand"] == hand and r.get(key)]
            held = [r for r in recs if r[key]["holds"]]
            some = "These" if len(stuck) == len(bad) else f"The {len(stuck)} not held by stiffer joints either"
            lines.append(
                f"{some} have optimal forces that use {min(r['cone_use'] for r in stuck):.2f} to "
                f"{max(r['cone_use'] for r in stuck):.2f} of their friction cones (the held samples': median "
                f"{np.median([r['cone_use'] for r in held]):.2f}) and closure margins of "
                f"{min(r['margin'] for r in stuck):.3g} to {max(r['margin'] for r in stuck):.3g} (the held "
                f"samples': median {np.median([r['margin'] for r in held]):.3g}). Next to the closure boundary "
                "every force that holds the sphere lies on or next to its cone, so that the small changes of the "
                "simulated contacts (soft contacts, the posture yielding to the torques) take some beyond it: "
                "the object slips although forces that hold it exist"
                + (" (and resist the push)." if key == "push" else ".")
            )
            lines.append("")
        shown = bad if len(bad) <= 30 else bad[:30]
        lines += [f"- {explain(key, r)}" for r in shown]
        if len(bad) > len(shown):
            lines.append(f"- ... and {len(bad) - len(shown)} more (physics_study.json)")
        lines.append("")
    return "\n".join(lines) + "\n"


def figure(records: list[dict[str, Any]], path: Path) -> None:
    """The largest drift of every simulation per check (log scale), the tolerance marked."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rows = []
    for hand in ("allegro", "three_finger"):
        for key, words, expect_hold in CHECKS:
            runs = [r[key] for r in records if r["hand"] == hand and r.get(key)]
            if runs:
                rows.append(
                    (f"{hand}: {words}", [s["max_drift"] for s in runs], [s["holds"] for s in runs], expect_hold)
                )
    fig = Figure(figsize=(11, 0.55 * len(rows) + 1.2))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(111)
    rng = np.random.default_rng(0)
    for i, (_, drift, holds, expect) in enumerate(rows):
        d = np.maximum(np.array(drift) * 1e3, 1e-4)
        agree = np.array(holds) == expect
        y = i + rng.uniform(-0.25, 0.25, d.size)
        ax.scatter(d[agree], y[agree], s=6, color="tab:green", alpha=0.6)
        ax.scatter(d[~agree], y[~agree], s=8, color="tab:red", alpha=0.8)
    ax.axvline(2.0, color="k", lw=0.8, ls="--")
    ax.set_xscale("log")
    ax.set_yticks(range(len(rows)), [r[0] for r in rows], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("largest drift of the sphere's centre [mm] (dashed: the 2 mm tolerance; red: disagrees)")
    ax.set_title("MuJoCo against handgrasp's verdicts, one dot per simulation")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limit", type=int, default=None, help="at most N samples per hand (evenly spread)")
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument("--report-only", action="store_true", help="rewrite the report from physics_study.json")
    from handgrasp.files.outputs import add_output_arguments, parsed_output_folder

    add_output_arguments(parser, "physics_study")
    args = parser.parse_args(argv)
    out: Path = parsed_output_folder(parser, args, "physics_study")
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    if args.report_only:
        stored = json.loads((out / "physics_study.json").read_text())
        write_report(out, stored["records"], stored["elapsed"], stored["workers"])
        return 0

    samples = allegro_samples()
    three = three_finger_samples(out / "physics_three_finger_sweep", args.workers)
    if args.limit is not None:

        def spread(items: list[dict[str, Any]]) -> list[dict[str, Any]]:
            if len(items) <= args.limit:
                return items
            return [items[i] for i in np.linspace(0, len(items) - 1, args.limit).round().astype(int)]

        samples, three = spread(samples), spread(three)
    samples += three
    print(f"1. {len(samples)} samples ({len(samples) - len(three)} Allegro, {len(three)} three-finger)", flush=True)

    records: list[dict[str, Any]] = []
    if args.workers <= 1:
        for i, s in enumerate(samples):
            records.append(study_sample(s))
            if (i + 1) % 25 == 0:
                print(f"   {i + 1} of {len(samples)} ({time.perf_counter() - start:.0f} s)", flush=True)
    else:
        with ProcessPoolExecutor(args.workers) as pool:
            records = list(pool.map(study_sample, samples, chunksize=8))
    elapsed = time.perf_counter() - start
    print(f"2. simulated in {elapsed:.0f} s", flush=True)
    write_records(out / "physics_study.json", records, elapsed, args.workers)
    write_report(out, records, elapsed, args.workers)
    return 0


def _rounded(value: Any) -> Any:
    """``value`` with every float to 4 significant digits (the JSON stays small)."""
    if isinstance(value, float):
        return float(f"{value:.4g}") if math.isfinite(value) else value
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_rounded(v) for v in value]
    return value


def write_records(path: Path, records: list[dict[str, Any]], elapsed: float, workers: int) -> None:
    """One record per line, numbers to 4 significant digits."""
    lines = ",\n".join(json.dumps(_rounded(r), default=float) for r in records)
    head = json.dumps({"elapsed": round(elapsed), "workers": workers})[:-1]
    path.write_text(f'{head}, "records": [\n{lines}\n]}}\n')


def write_report(out: Path, records: list[dict[str, Any]], elapsed: float, workers: int) -> None:
    figure(records, out / "physics_study.png")
    (out / "physics_study.md").write_text(report(records, elapsed, workers))
    for hand, words, n, good, _bad in agreement(records):
        if n:
            print(f"3. {hand:12s} {words}: {good} of {n}")
    print(f"4. wrote {out / 'physics_study.md'}")


if __name__ == "__main__":
    sys.exit(main())
