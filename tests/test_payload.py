"""The payload of a hand grasp along gravity (``handgrasp analyze`` on a hand document): the
largest object mass held within the cones and the bounds, and the joint that limits it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from handgrasp.cli import main
from handgrasp.core.analyze import analyze, format_table, payload_capacity
from handgrasp.core.solve import check_existence
from handgrasp.files.grasp_file import load_grasp_file
from handgrasp.files.hand_document import spec_from_hand_document

ROOT = Path(__file__).resolve().parents[1]


def _three_doc(**changes: object) -> dict:
    doc = {
        "hand": "three_finger_hand",
        "posture": [0.0] * 9,
        "object": {"type": "sphere", "radius": 0.03, "position": [0, 0, 0.12], "mass": 0.1},
        "contacts": [{"finger": "f0", "mu": 0.5}, {"finger": "f1", "mu": 0.5}, {"finger": "f2", "mu": 0.5}],
    }
    doc.update(changes)
    return doc


@pytest.mark.parametrize("solver", ["native", "cvxpy"])
def test_payload_brackets_by_existence(tmp_path, solver):
    """Independent route: the object's weight at 0.99 and 1.01 times the payload, asked as plain
    force existence: yes, then no."""
    spec = spec_from_hand_document(_three_doc(), tmp_path)
    p = payload_capacity(spec, solver)
    assert p is not None and p.status == "optimal" and 0.5 < p.mass < 5.0
    g = 9.81
    assert p.force == pytest.approx(p.mass * g)
    weight = np.array([0, 0, g, 0, 0, 0])  # a sphere's centre of mass at its reference point
    for factor, expected in ((0.99, True), (1.01, False)):
        r = check_existence(spec.grasp, factor * p.mass * weight, spec.bounds, solver=solver)
        assert bool(r.feasible) is expected, (factor, r.margin)
    # the first joint of each finger carries the load (symmetric fingers)
    assert set(p.limiting_joints) == {"f0_j1", "f1_j1", "f2_j1"}


def test_payload_is_the_total_mass_whatever_the_documents_mass(tmp_path):
    light = payload_capacity(spec_from_hand_document(_three_doc(), tmp_path))
    doc = _three_doc()
    doc["object"] = {**doc["object"], "mass": 0.5}
    heavy = payload_capacity(spec_from_hand_document(doc, tmp_path))
    assert light.mass == pytest.approx(heavy.mass, rel=1e-6)


def test_payload_with_an_offset_centre_of_mass_and_a_wrench(tmp_path):
    """With a centre of mass off the reference point and an external wrench the capacity is
    still bracketed by existence of base + s * (-g, -c x g)."""
    doc = _three_doc(external_wrench=[0.1, 0, 0, 0, 0, 0])
    doc["object"] = {**doc["object"], "center_of_mass": [0.005, 0, 0]}
    spec = spec_from_hand_document(doc, tmp_path)
    p = payload_capacity(spec)
    task = spec.payload
    g = np.array([0, 0, -9.81])
    np.testing.assert_allclose(task.direction, np.concatenate([-g, -np.cross([0.005, 0, 0], g)]))
    np.testing.assert_allclose(task.base, [-0.1, 0, 0, 0, 0, 0], atol=1e-15)
    assert check_existence(spec.grasp, task.base + 0.99 * p.mass * task.direction, spec.bounds).feasible
    assert not check_existence(spec.grasp, task.base + 1.01 * p.mass * task.direction, spec.bounds).feasible


def test_effort_limits_bound_the_payload(tmp_path):
    """Halving the joints' limits (no force box, joints limit) halves the payload less the
    finger links' own weight: a check that the limits are used, and that a number overrides."""
    base = payload_capacity(spec_from_hand_document(_three_doc(), tmp_path))
    tight = payload_capacity(spec_from_hand_document(_three_doc(effort_limits=0.1), tmp_path))
    assert tight.mass < 0.2 * base.mass


def test_cli_reports_the_payload(capsys, tmp_path):
    path = tmp_path / "three.yaml"
    path.write_text(yaml.safe_dump(_three_doc()))
    assert main(["analyze", str(path), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert set(obj["payload"]) == {"mass", "force", "status", "limiting_joints", "limiting", "note"}
    assert obj["payload"]["status"] == "optimal" and obj["payload"]["mass"] > 0.5
    assert obj["payload"]["note"] == ""
    assert {"bound", "multiplier"} == set(obj["payload"]["limiting"][0])
    assert main(["analyze", str(path)]) == 0
    out = capsys.readouterr().out
    assert "payload       :" in out and "kg" in out and "limited by  : f" in out


def test_plain_grasps_have_no_payload(capsys):
    spec = load_grasp_file(ROOT / "examples" / "grasps" / "four_finger_box.json")
    a = analyze(spec, payload=True)
    assert a.payload is None and "payload" not in a.to_json() and "payload" not in format_table(a)


def test_allegro_urdf_limits_get_a_note(tmp_path):
    doc = yaml.safe_load((ROOT / "examples" / "allegro_sphere.yaml").read_text())
    a = analyze(spec_from_hand_document(doc, ROOT / "examples"), payload=True)
    assert "15 N m" in a.payload.note and "effort_limits" in a.payload.note
    assert "note        : effort limits are the Allegro URDF's" in format_table(a)
    assert "15 N m" in a.to_json()["payload"]["note"]
    doc["effort_limits"] = 0.7
    a = analyze(spec_from_hand_document(doc, ROOT / "examples"), payload=True)
    assert a.payload.note == ""
