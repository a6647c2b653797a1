"""Collisions in sweeps: the ``collisions`` analysis columns and the collision-aware contact IK.

The columns are checked against the collision report of the sample's posture and, for the
deepest link box, against the sphere-box closed form in the box's frame (tolerance 1e-9 m);
with ``base.ik.collision_margin`` every sample in contact keeps the margin (1e-6 m).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from handgrasp.hand import load_hand
from handgrasp.hand.collisions import check_collisions, collision_model
from handgrasp.hand.objects import object_from_dict
from handgrasp.sweep import read_table, run_sweep
from handgrasp.sweep.spec import SweepSpecError, parse_sweep_spec

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "examples" / "allegro_sphere.yaml"
FINGERS = ("index", "middle", "ring", "thumb")


def _spec(tmp_path: Path, analyses: dict, ik: dict | bool | None = None) -> Path:
    base = yaml.safe_load(BASE.read_text())
    if ik is not None:
        base["ik"] = ik
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))
    spec = {
        "name": "collisions",
        "base": "base.yaml",
        "parameters": {"object.position[0]": {"from": 0.076, "to": 0.086, "num": 3}, "object.radius": [0.038, 0.044]},
        "analyses": analyses,
    }
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _rows(out: Path) -> list[dict]:
    table = read_table(out).to_pydict()
    return [{k: v[i] for k, v in table.items()} for i in range(len(table["sample"]))]


def _box_in_sphere(c_box: np.ndarray, half: np.ndarray, radius: float) -> float:
    return radius - float(np.linalg.norm(np.maximum(np.abs(c_box) - half, 0.0)))


def test_collision_columns_match_the_report_and_the_closed_form(tmp_path) -> None:
    spec = _spec(tmp_path, {"force_closure": True, "collisions": {"self": False}}, ik={"collision_margin": None})  # no margin
    run_sweep(spec, tmp_path / "out", engine="serial", progress=False)
    hand = load_hand("allegro_right_hand")
    model = collision_model(hand)
    base = yaml.safe_load(BASE.read_text())
    rows = _rows(tmp_path / "out")
    assert len(rows) == 6 and all(r["status"] == "ok" for r in rows)
    for row in rows:
        values = np.array([row[f"q.{j}"] for j in hand.joint_names])
        obj_doc = dict(base["object"], radius=row["object.radius"])
        obj_doc["position"] = [row["object.position[0]"], *base["object"]["position"][1:]]
        obj = object_from_dict(obj_doc, ROOT / "examples")
        posture = hand.at(values, check_limits=False)
        report = check_collisions(posture, obj, contact_fingers=FINGERS, self_collision=False)
        assert report.deepest is not None
        assert row["collisions.link"] == report.deepest.link and row["collisions.other"] == "object"
        assert abs(row["collisions.depth"] - report.deepest.depth) < 1e-12
        depths = []
        for i, geometry in enumerate(model.geometries):
            if model.links[i] == row["collisions.link"] and hasattr(geometry.geometry, "halfSide"):
                T = posture.joint_placement(geometry.parentJoint) * geometry.placement
                c_box = T.rotation.T @ (obj.pose.position - T.translation)
                depths.append(_box_in_sphere(c_box, np.asarray(geometry.geometry.halfSide), obj.radius))
        assert depths and abs(max(depths) - row["collisions.depth"]) < 1e-9
        assert row["collisions.depth"] > 0  # without the margin the example's IK postures penetrate


def test_a_collision_margin_in_the_base_document_keeps_every_sample_clear(tmp_path) -> None:
    spec = _spec(tmp_path, {"force_closure": True, "collisions": {"self": False}}, ik={"collision_margin": 0.001})
    run_sweep(spec, tmp_path / "out", engine="serial", progress=False)
    rows = _rows(tmp_path / "out")
    assert rows and all(r["status"] == "ok" for r in rows)
    for row in rows:
        assert row["collisions.depth"] <= -1e-3 + 1e-6, row
        assert row["ik.blocking"] == "" and row["ik.max_gap"] <= 1e-6


def test_collision_options_are_checked(tmp_path) -> None:
    base = yaml.safe_load(BASE.read_text())
    doc = {"base": base, "parameters": {"object.radius": [0.04]}, "analyses": {"collisions": {"self": "yes"}}}
    with pytest.raises(SweepSpecError, match="analyses.collisions.self"):
        parse_sweep_spec(doc, ROOT / "examples")
    doc["analyses"] = {"collisions": True}
    doc["base"] = dict(base, ik={"collision_margin": -0.001})
    with pytest.raises(SweepSpecError, match="base.ik.collision_margin"):
        parse_sweep_spec(doc, ROOT / "examples")
    doc["base"] = dict(base, ik={"collision_margin": 0.002})
    spec = parse_sweep_spec(doc, ROOT / "examples")
    assert spec.ik.collision_margin == 0.002 and spec.analyses.collisions and spec.analyses.self_collision
    assert spec.to_payload()["contact_ik"]["collision_margin"] == 0.002
    doc["base"] = dict(base, ik=True)  # 1 mm unless told otherwise
    from handgrasp.hand.contact_ik import RECOMMENDED_COLLISION_MARGIN
    from handgrasp.sweep.spec import DEFAULT_COLLISION_MARGIN

    assert DEFAULT_COLLISION_MARGIN == RECOMMENDED_COLLISION_MARGIN == 1e-3
    spec = parse_sweep_spec(doc, ROOT / "examples")
    assert spec.ik.collision_margin == 1e-3 and spec.to_payload()["contact_ik"]["collision_margin"] == 1e-3
    doc["base"] = dict(base, ik={"tolerance": 1e-6})
    assert parse_sweep_spec(doc, ROOT / "examples").ik.collision_margin == 1e-3
    doc["base"] = dict(base, ik={"collision_margin": None})
    assert "collision_margin" not in parse_sweep_spec(doc, ROOT / "examples").to_payload()["contact_ik"]
