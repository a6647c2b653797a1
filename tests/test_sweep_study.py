"""The Allegro sphere study and the sweep benchmark run end to end (small grids)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[1]


def test_allegro_sphere_study_quick(tmp_path):
    out = tmp_path / "study"
    command = [
        sys.executable,
        str(ROOT / "analysis" / "allegro_sphere_study.py"),
        "--quick",
        "--out",
        str(out),
        "--engine",
        "serial",
        "--no-progress",
    ]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "(1 computed, 0 already done)" in done.stdout
    assert "agrees with mu_min <= 0.5 for" in done.stdout and "certificate verified): True" in done.stdout
    report = (out / "report.md").read_text()
    for figure in (
        "force_closure_margin.png",
        "payload.png",
        "min_friction.png",
        "torque_usage.png",
        "margin_vs_x.png",
        "closure_share.png",
    ):
        assert f"({figure})" in report and (out / figure).read_bytes()[:4] == b"\x89PNG"
    assert "| limiting bound | grasps |" in report and "joint_" in report
    rows = pq.read_table(out / "sweep" / "results.parquet").to_pylist()
    statuses = {r["status"] for r in rows}
    assert statuses == {"ok", "ik_failed"}  # the ranges have successes and failures
    closure = {r["force_closure.answer"] for r in rows if r["status"] == "ok"}
    assert closure == {True, False}
    again = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "(0 computed, 1 already done)" in again.stdout


def test_sweep_bench_small(tmp_path):
    report = tmp_path / "bench.md"
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "analysis" / "sweep_bench.py"),
            "--samples",
            "96",
            "--chunk-size",
            "32",
            "--workers",
            "2",
            "--out",
            str(tmp_path / "b"),
            "--report",
            str(report),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "samples/s" in done.stdout and "equal to the bit (timings aside): True" in done.stdout
    text = report.read_text()
    assert "| one process" in text and "contact IK" in text
