"""The examples a new user copies from run and print what their docstrings promise."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def test_allegro_sphere_script_reports_and_cross_checks():
    done = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "allegro_sphere.py")], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert "all fingers in contact" in out
    assert "force closure: yes" in out
    assert "payload capacity" in out and "tau_" in out  # a joint limit blocks the payload
    rnea = float(out.split("rnea(q, 0, 0, f_ext)| = ")[1].split()[0])
    assert rnea < 1e-10  # J^T x + g against Pinocchio's RNEA with the contact forces applied


def test_allegro_hand_grasp_file_with_matrices():
    done = subprocess.run(
        [sys.executable, "-m", "handgrasp.cli", "analyze", str(ROOT / "examples" / "allegro_sphere.yaml"), "--json", "--matrices"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    obj = json.loads(done.stdout)
    assert obj["force_closure"]["has_force_closure"] is True
    J = np.array(obj["jacobian"])
    G = np.array(obj["grasp_map"])
    assert G.shape == (6, 16) and J.shape == (16, 16)
    assert len(obj["gravity_torques"]) == 16
    assert [c["finger"] for c in obj["contacts"]] == ["index", "middle", "ring", "thumb"]
    assert max(abs(c["gap"]) for c in obj["contacts"]) < 1e-4
    x = np.array(obj["optimization"]["force"])
    tau = np.array(obj["optimization"]["joint_torques"])
    assert np.allclose(J.T @ x + np.array(obj["gravity_torques"]), tau, atol=1e-9)
    assert np.allclose(G @ x, [0, 0, 0.981, 0, 0, 0], atol=1e-8)
