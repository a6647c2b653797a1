"""``handgrasp view STANCE``: the page of a stance (robot meshes, ground, cones, force arrows),
checked on the recorded Meshcat commands (the browser test renders hand views)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.skipif(importlib.util.find_spec("meshcat") is None, reason="Meshcat is not installed")

ROOT = Path(__file__).resolve().parents[1]


def test_go2_view_draws_robot_ground_cones_and_forces(tmp_path):
    from handgrasp.cli import main
    from handgrasp.viz.stance_view import view_stance_file

    view = view_stance_file(ROOT / "examples" / "robots" / "go2_stand.yaml")
    scene = view.scene
    assert [c.label for c in scene.contacts] == ["FL", "FR", "RL", "RR"]
    # the arrows are the MAXDET forces: they carry the weight
    forces = np.array([c.force for c in scene.contacts])
    assert forces[:, 2].sum() == pytest.approx(16.085 * 9.81, rel=1e-9)
    paths = [g.path for g in scene.glyphs]
    assert "surfaces/ground" in paths
    assert sum(p.startswith("contacts/") and p.endswith("/cone") for p in paths) == 4
    nodes = [cmd for cmd in view.recorder.packed_commands() if b"handgrasp/robot/" in cmd]
    assert len(nodes) > 10  # the robot's visual meshes, one node per link mesh
    # every robot frame lies inside the sphere the camera frames
    from handgrasp.files.stance_document import load_stance_file
    from handgrasp.viz.stance_view import robot_points

    stance, _ = load_stance_file(ROOT / "examples" / "robots" / "go2_stand.yaml")
    assert np.linalg.norm(robot_points(stance.posture) - scene.center, axis=1).max() < scene.radius
    out = tmp_path / "go2.html"
    assert main(["view", str(ROOT / "examples" / "robots" / "go2_stand.yaml"), "--html", str(out)]) == 0
    assert out.stat().st_size > 100_000
