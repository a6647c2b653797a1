"""Base shifts with the feet held, and stance sweeps (``handgrasp sweep`` over a stance document)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from handgrasp.core.exceptions import InvalidInputError
from handgrasp.files.stance_document import stance_from_document
from handgrasp.robot import Robot
from handgrasp.sweep.paths import SweepSpecError

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def talos() -> Robot:
    return Robot.from_name("talos")


def test_base_shift_holds_the_soles_in_place(talos):
    doc = {"robot": talos, "contacts": ["left", "right"]}
    still = stance_from_document(doc, ROOT)
    moved = stance_from_document({**doc, "base_shift": [0.02, 0.05, -0.03]}, ROOT)
    for link in ("left_sole_link", "right_sole_link"):
        a, b = still.posture.placement(link), moved.posture.placement(link)
        assert np.abs(a.translation - b.translation).max() < 1e-9
        assert np.abs(a.rotation - b.rotation).max() < 1e-9
    shift = moved.posture.base_pose.position - still.posture.base_pose.position
    assert shift == pytest.approx([0.02, 0.05, -0.03], abs=1e-12)
    assert np.abs(np.array([c.point for c in moved.contacts]) - [c.point for c in still.contacts]).max() < 1e-9
    assert moved.com[1] - still.com[1] > 0.03  # the CoM follows the base (the arms ride along)


def test_a_shift_out_of_reach_names_the_feet(talos):
    with pytest.raises(InvalidInputError, match=r"base_shift: the feet cannot be held.*left_sole_link"):
        stance_from_document({"robot": talos, "contacts": ["left", "right"], "base_shift": [0.0, 0.0, 0.3]}, ROOT)


def _spec(tmp_path: Path, parameters: dict) -> Path:
    spec = {
        "name": "talos_shift",
        "base": {
            "robot": "talos",
            "contacts": [{"foot": "left"}, {"foot": "right"}],
            "base_shift": [0.0, 0.0, 0.0],
            "least_friction": False,
        },
        "parameters": parameters,
        "analyses": {"push": False},
    }
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def test_stance_sweep_writes_one_row_per_sample(tmp_path):
    import pyarrow.parquet as pq

    from handgrasp.cli import main

    spec = _spec(tmp_path, {"base_shift[1]": [0.0, 0.2, 0.5]})
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    rows = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    assert [r["base_shift[1]"] for r in rows] == [0.0, 0.2, 0.5]
    assert rows[0]["status"] == "ok" and rows[0]["can_stand"] is True
    # 0.2 m sideways: reachable, but the CoM is out of the support polygon; 0.5 m is out of reach
    assert rows[1]["status"] == "ok" and rows[1]["can_stand"] is False and rows[1]["limiting_joint"] == ""
    assert rows[2]["status"] == "invalid" and "cannot be held" in rows[2]["error"]
    assert rows[0]["com.y"] == pytest.approx(0.0012, abs=5e-4)


def test_stance_sweep_keeps_the_robot_and_feet_fixed(tmp_path):
    from handgrasp.sweep.stances import load_stance_sweep

    with pytest.raises(SweepSpecError, match="'robot' is fixed"):
        load_stance_sweep(_spec(tmp_path, {"robot": ["go2"]}))
    with pytest.raises(SweepSpecError, match="feet in contact are fixed"):
        load_stance_sweep(_spec(tmp_path, {"contacts[0].foot": ["right"]}))
    with pytest.raises(SweepSpecError, match="keys of a stance document"):
        load_stance_sweep(_spec(tmp_path, {"object.radius": [1.0]}))


def test_support_region_study_quick(tmp_path):
    """The study's own cross check (friction-only existence against the support polygon) passes."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("support_region", ROOT / "analysis" / "support_region.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--quick", "--out", str(tmp_path)]) == 0
    report = (tmp_path / "support_region.md").read_text()
    assert "Disagreements in all: 0" in report
    assert (tmp_path / "support_region.png").stat().st_size > 10_000
    hull = module.convex_hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]]))
    assert len(hull) == 4 and module.signed_distance(hull, np.array([0.5, 0.25])) == pytest.approx(0.25)
    assert module.signed_distance(hull, np.array([2.0, 0.5])) == pytest.approx(-1.0)
