"""Where can Go2 and TALOS stand? The torque-limited support region against the classic
friction-only support polygon.

Problem: a robot at its SRDF posture (Go2 ``standing``, TALOS ``half_sitting``) with its base
moved over a grid of horizontal shifts ``(dx, dy)``, the feet held where they stand (the legs'
joints solved for it, ``base_shift`` in the stance document), on flat ground with mu = 0.6
(Go2's feet as rolling 2.26 cm spheres, TALOS's soles as their four corners), carrying a
payload at the base's origin. At each shift: can it stand (force existence with the exact
cones) with the motors' effort limits of the URDF, and with no effort limits at all (friction
alone)? The classic answer is the support polygon: static equilibrium on flat ground with
enough friction holds exactly when the centre of mass (robot and payload) projects inside the
convex hull of the contact points.

Steps: 1. the stance sweep specs (one per robot and limits, the payload a parameter), written
next to the results; 2. the sweeps (``handgrasp sweep`` runs the same specs); 3. the support
polygon of each sample and its CoM inside or not; 4. cross check by an independent route: the
friction-only answers against the polygon (they must agree, up to samples within 2 mm of its
edge); 5. the torque-limited region: how much of the polygon remains, and which joints stop
the robot where it does not; 6. the report ``support_region.md`` and ``support_region.png``.

Run: ``python analysis/support_region.py [--quick] [--out DIR | --update-results]``. The sweeps
go to ``out/support_region/sweeps/`` (or ``DIR/sweeps``); ``--update-results`` writes the report
and the figure into ``analysis/results/``.
"""

from __future__ import annotations

import argparse
import math
import time
from collections import Counter
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]

#: Per robot: feet, grid of base shifts [m] (x and y: from, to, num), payloads [kg], friction.
ROBOTS = {
    "go2": {
        "contacts": [{"foot": f, "radius": 0.0226, "mu": 0.6} for f in ("FL", "FR", "RL", "RR")],
        "x": (-0.22, 0.22, 23),
        "y": (-0.12, 0.12, 13),
        "payloads": [0.0, 60.0],
    },
    "talos": {
        "contacts": [{"foot": f, "mu": 0.6} for f in ("left", "right")],
        "x": (-0.14, 0.14, 15),
        "y": (-0.16, 0.16, 17),
        "payloads": [0.0, 250.0],
    },
}

#: Effort limits of the two variants: the URDF's, and none (1e9 N m).
VARIANTS = {"torque": None, "friction": 1.0e9}

#: Samples whose CoM is closer than this to the polygon's edge are not compared [m].
EDGE = 2e-3


def sweep_spec(robot: str, variant: str, quick: bool) -> dict:
    cfg = ROBOTS[robot]
    (x0, x1, nx), (y0, y1, ny) = cfg["x"], cfg["y"]
    if quick:
        nx, ny = 5, 3
    base = {
        "robot": robot,
        "contacts": cfg["contacts"],
        "base_shift": [0.0, 0.0, 0.0],
        "payload": {"mass": 0.0},
        "least_friction": False,
    }
    if VARIANTS[variant] is not None:
        base["effort_limits"] = VARIANTS[variant]
    return {
        "name": f"support_{robot}_{variant}",
        "base": base,
        "parameters": {
            "payload.mass": list(cfg["payloads"]),
            "base_shift[0]": {"from": x0, "to": x1, "num": nx},
            "base_shift[1]": {"from": y0, "to": y1, "num": ny},
        },
        "sampling": "grid",
        "analyses": {"push": False, "least_friction": False},
    }


def polygon_check(rows: list[dict], robot: str) -> list[dict]:
    """Per sample: the support polygon (convex hull of the contact points, xy: the feet are held,
    so the unshifted stance's), the CoM of robot and payload, and its signed distance to the
    polygon's edge (> 0 inside) [m]."""
    from handgrasp.files.stance_document import stance_from_document

    stance = stance_from_document({"robot": robot, "contacts": ROBOTS[robot]["contacts"]}, ROOT)
    hull = convex_hull(np.array([c.point[:2] for c in stance.contacts]))
    base0 = stance.posture.base_pose.position[:2]
    m = stance.mass
    out = []
    for r in rows:
        if r["status"] != "ok":
            out.append({**r, "inside": None, "edge": math.nan, "polygon": hull})
            continue
        mp = float(r["payload.mass"])
        base = base0 + np.array([r["base_shift[0]"], r["base_shift[1]"]])
        com = (m * np.array([r["com.x"], r["com.y"]]) + mp * base) / (m + mp)
        d = signed_distance(hull, com)
        out.append({**r, "inside": d > 0, "edge": d, "polygon": hull, "com": com})
    return out


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of 2-D points, counter-clockwise (Andrew's monotone chain)."""
    P = sorted(map(tuple, np.round(points, 12)))
    if len(P) <= 2:
        return np.array(P)

    def half(seq):
        h: list = []
        for p in seq:
            while len(h) >= 2 and _cross2(np.subtract(h[-1], h[-2]), np.subtract(p, h[-2])) <= 0:
                h.pop()
            h.append(p)
        return h

    lower, upper = half(P), half(reversed(P))
    return np.array(lower[:-1] + upper[:-1])


def _cross2(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def signed_distance(hull: np.ndarray, p: np.ndarray) -> float:
    """Distance of ``p`` to the polygon's edge, positive inside [m]."""
    n = len(hull)
    dists, inside = [], True
    for i in range(n):
        a, b = hull[i], hull[(i + 1) % n]
        e = b - a
        t = float(np.clip((p - a) @ e / (e @ e), 0.0, 1.0))
        dists.append(float(np.linalg.norm(p - (a + t * e))))
        if _cross2(e, p - a) < 0:
            inside = False
    d = min(dists)
    return d if inside else -d


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a small grid (tests)")
    from handgrasp.files.outputs import add_output_arguments, default_output_folder, parsed_output_folder, shown

    add_output_arguments(parser, "support_region", "report and figure")
    args = parser.parse_args(argv)
    out: Path = parsed_output_folder(parser, args, "support_region")
    sweeps = (default_output_folder("support_region") if args.update_results else out) / "sweeps"
    sweeps.mkdir(parents=True, exist_ok=True)

    import pyarrow.parquet as pq

    from handgrasp.sweep.stances import run_stance_sweep

    start = time.perf_counter()
    results: dict[tuple[str, str], list[dict]] = {}
    # 1-2. the specs and the sweeps ---------------------------------------------------------------
    for robot in ROBOTS:
        for variant in VARIANTS:
            spec = sweep_spec(robot, variant, args.quick)
            path = sweeps / f"{spec['name']}.yaml"
            text = "# Generated by analysis/support_region.py; `handgrasp sweep` runs it too.\n"
            path.write_text(text + yaml.safe_dump(spec, sort_keys=False))
            t = time.perf_counter()
            table = run_stance_sweep(path, sweeps / spec["name"])
            rows = pq.read_table(table).to_pylist()
            results[(robot, variant)] = rows
            print(f"{spec['name']}: {len(rows)} samples in {time.perf_counter() - t:.1f} s")

    # 3-5. polygon, cross check, torque-limited region ---------------------------------------------
    lines = [
        "# Support regions of Go2 and TALOS: torque limits against the support polygon",
        "",
        "Generated by `analysis/support_region.py`"
        + (" (`--quick`: a small grid)" if args.quick else "")
        + f" in {time.perf_counter() - start:.0f} s. Each sample is a stance document (the robot's SRDF",
        "posture, the base shifted by `(dx, dy)`, the feet held where they stand, mu = 0.6, a payload at",
        "the base's origin) answered by `handgrasp.robot.analyze_stance` through a stance sweep",
        "(`handgrasp sweep SPEC`, the specs next to the sweeps' tables). *Torque-limited*: the URDF's",
        "effort limits; *friction only*: none. The classic support polygon is the convex hull of the",
        "contact points; the centre of mass of robot and payload inside it is the classic criterion.",
        "",
        "| robot | payload [kg] | reachable shifts | CoM inside polygon | stands, friction only "
        "| agrees with polygon | stands, torque-limited | share of the polygon kept "
        "| limiting joints outside the torque region |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    figure_data = []
    mismatches_total = 0
    for robot in ROBOTS:
        fr = polygon_check(results[(robot, "friction")], robot)
        tq = results[(robot, "torque")]
        for payload in ROBOTS[robot]["payloads"]:
            idx = [i for i, r in enumerate(fr) if r["payload.mass"] == payload]
            ok = [i for i in idx if fr[i]["status"] == "ok" and tq[i]["status"] == "ok"]
            inside = [i for i in ok if fr[i]["inside"]]
            f_stand = [i for i in ok if fr[i]["can_stand"]]
            compared = [i for i in ok if abs(fr[i]["edge"]) > EDGE]
            agree = sum(bool(fr[i]["can_stand"]) == bool(fr[i]["inside"]) for i in compared)
            mismatches_total += len(compared) - agree
            t_stand = [i for i in ok if tq[i]["can_stand"]]
            kept = len([i for i in inside if tq[i]["can_stand"]]) / max(len(inside), 1)
            blame = Counter(
                tq[i]["limiting_joint"] for i in f_stand if not tq[i]["can_stand"] and tq[i]["limiting_joint"]
            )
            blamed = ", ".join(f"{j} ({n})" for j, n in blame.most_common(3)) or "-"
            lines.append(
                f"| {robot} | {payload:g} | {len(ok)} of {len(idx)} | {len(inside)} | {len(f_stand)} | "
                f"{agree} of {len(compared)} | {len(t_stand)} | {kept:.0%} | {blamed} |"
            )
            figure_data.append((robot, payload, [fr[i] for i in ok], [tq[i] for i in ok]))
    lines += [
        "",
        "*Reachable shifts*: the samples where the legs can hold the feet (the others are out of the",
        "legs' reach or joint limits, status `invalid`). *Agrees with polygon*: friction-only existence",
        f"against the CoM inside the polygon, for the samples farther than {EDGE * 1000:g} mm from its edge",
        "(an independent route: with mu = 0.6 on flat ground, the vertical forces alone decide it).",
        f"Disagreements in all: {mismatches_total}. *Share of the polygon kept*: of the samples whose CoM",
        "is inside the polygon, those that also stand with the motors' limits. *Limiting joints*: the",
        'joint named first by the certificate of the torque-limited "no" where friction alone stands',
        "(samples per joint, the three most frequent).",
        "",
        "![support regions](support_region.png)",
        "",
        "Each dot is a sample's centre of mass (robot and payload) on the ground plane: green, it stands",
        "with the motors' limits; orange, only without them (friction alone); grey, not even then. The",
        "outlines are the support polygons (the feet do not move: one polygon per robot).",
    ]
    report = out / "support_region.md"
    report.write_text("\n".join(lines) + "\n", encoding="utf-8")
    figure(figure_data, out / "support_region.png")
    print(f"wrote {shown(report)} and {shown(out / 'support_region.png')}")
    if mismatches_total:
        print(f"CROSS CHECK FAILED: {mismatches_total} samples where friction-only existence and the polygon disagree")
        return 1
    return 0


def figure(data: list, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(data), figsize=(4.2 * len(data), 4.4))
    for ax, (robot, payload, fr, tq) in zip(np.atleast_1d(axes), data):
        com = np.array([r["com"] for r in fr]).reshape(-1, 2)
        t_ok = np.array([bool(r["can_stand"]) for r in tq])
        f_ok = np.array([bool(r["can_stand"]) for r in fr])
        colors = np.where(t_ok, "#2a9d8f", np.where(f_ok, "#f4a261", "#b0b0b0"))
        if len(com):
            ax.scatter(com[:, 0], com[:, 1], c=colors, s=14, edgecolors="none")
            hull = fr[0]["polygon"]
            ring = np.vstack([hull, hull[:1]])
            ax.plot(ring[:, 0], ring[:, 1], "k-", lw=1.2)
        ax.set_title(f"{robot}, payload {payload:g} kg")
        ax.set_xlabel("CoM x [m]")
        ax.set_ylabel("CoM y [m]")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
