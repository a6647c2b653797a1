"""Success rate and time of the collision-aware contact IK (1 mm margin), with and without
per-finger restarts, on a grid of three-finger-hand cases and on the Allegro sphere study's
objects. Prints a table; writes nothing.

Run: ``python analysis/ik_restarts_bench.py [--hand three|allegro|both] [--seeds free,grid ...]
[--restarts N] [--quick]``.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time
from pathlib import Path

import numpy as np
import yaml

from handgrasp.hand import contact_ik as ck
from handgrasp.hand.collisions import check_collisions
from handgrasp.hand.model import load_hand
from handgrasp.hand.objects import Pose, Sphere

ROOT = Path(__file__).resolve().parents[1]
MARGIN = 1e-3


def three_finger_cases(quick: bool = False):
    hand = load_hand("three_finger_hand")
    radii = [0.03, 0.035, 0.04, 0.045]
    offsets = [(0.0, 0.0), (0.005, 0.002), (-0.004, 0.003)]
    heights = [0.07, 0.08, 0.09, 0.10, 0.11, 0.12]
    roughs = [0.3, 0.6]
    if quick:
        radii, heights = radii[::2], heights[::2]
    joints = [j for f in hand.fingers for j in hand.finger_joints(f)]
    for r, (x, y), z, q in itertools.product(radii, offsets, heights, roughs):
        yield hand, {j: q for j in joints}, Sphere(r, pose=Pose([x, y, z])), (r, x, y, z, q)


def allegro_cases(quick: bool = False):
    doc = yaml.safe_load((ROOT / "examples" / "allegro_sphere.yaml").read_text())
    hand = load_hand(doc["hand"])
    radii = [0.03, 0.035, 0.04, 0.045, 0.05]
    xs = np.round(np.arange(0.05, 0.11 + 1e-9, 0.015 if quick else 0.005), 4)
    zs = np.round(np.arange(0.03, 0.07 + 1e-9, 0.02 if quick else 0.01), 4)
    if quick:
        radii = radii[::2]
    for r, x, z in itertools.product(radii, xs, zs):
        yield hand, doc["posture"], Sphere(r, pose=Pose([x, 0.0, z])), (r, x, 0.0, z)


def run(cases, restarts: int, margin: float | None = MARGIN):
    rows = []
    for hand, posture, obj, key in cases:
        t = time.perf_counter()
        res = ck.solve_contact_ik(hand, posture, obj, collision_margin=margin, restarts=restarts)
        dt = time.perf_counter() - t
        ok = res.success
        if ok and margin is not None:  # independent check: every other link >= margin by check_collisions
            report = check_collisions(res.posture, obj, contact_fingers=res.fingers, self_collision=False)
            ok = all(p.depth <= -(MARGIN - 1e-6) for p in report.proximities if not p.fingertip)
        rows.append((key, ok, res.restarts, dt, tuple(res.unreached), tuple(res.blocking)))
    return rows


def summary(name: str, rows) -> str:
    n, ok = len(rows), sum(r[1] for r in rows)
    times = [r[3] for r in rows]
    return (
        f"{name}: {ok}/{n} ({100 * ok / n:.0f} %) succeed; median {1000 * statistics.median(times):.0f} ms, "
        f"mean {1000 * statistics.mean(times):.0f} ms, max {1000 * max(times):.0f} ms; "
        f"restarts total {sum(r[2] for r in rows)}"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hand", default="both", choices=["three", "allegro", "both"])
    ap.add_argument("--seeds", nargs="*", default=["nomargin", "none", "grid"], help="none: no restarts; "
                    "nomargin: the contact IK without a margin (reference); else RESTART_SEEDS, comma-separated")
    ap.add_argument("--restarts", type=int, default=ck.DEFAULT_RESTARTS)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--failures", action="store_true", help="list the failing cases")
    args = ap.parse_args()
    hands = {"three": three_finger_cases, "allegro": allegro_cases}
    for h in ["three", "allegro"] if args.hand == "both" else [args.hand]:
        for seeds in args.seeds:
            restarts = 0 if seeds in ("none", "nomargin") else args.restarts
            if restarts:
                ck.RESTART_SEEDS = tuple(seeds.split(","))
            rows = run(hands[h](args.quick), restarts, None if seeds == "nomargin" else MARGIN)
            print(summary(f"{h} seeds={seeds} restarts<={restarts}", rows), flush=True)
            if args.failures:
                for r in rows:
                    if not r[1]:
                        print("   fail", r[0], "unreached", r[4], "blocking", r[5])


if __name__ == "__main__":
    main()
