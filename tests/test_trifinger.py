"""TriFinger: the generated three-finger hand against three finger_edu models joined with
Pinocchio's ``appendModel`` (an independent route to ``J`` and ``g``), the fingertip radius
read off the mesh, the motors' limits, and the cube of ``examples/robots/trifinger_cube.yaml``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import trimesh

from handgrasp.cli import main
from handgrasp.core.analyze import analyze
from handgrasp.files.grasp_file import load_grasp_file
from handgrasp.hand import trifinger
from handgrasp.hand.model import Hand, example_robot_data_dir

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "robots" / "trifinger_cube.yaml"


@pytest.fixture(scope="module")
def hand() -> Hand:
    return Hand.from_name("trifinger")


@pytest.fixture(scope="module")
def analysis():
    spec = load_grasp_file(EXAMPLE)
    return analyze(spec, "native", payload=True)


def appended_model() -> pin.Model:
    """Three finger_edu models, joints and frames prefixed, each mounted with its base 0.29 m
    up, 0.1 m from the centre at 0, 120, 240 degrees, turned to face the centre."""
    share = example_robot_data_dir()
    finger = pin.buildModelFromUrdf(str(share / trifinger.FINGER_URDF))
    out = pin.Model()
    for name, angle in trifinger.FINGERS.items():
        m = pin.Model(finger)
        for j in range(1, m.njoints):
            m.names[j] = name + "_" + m.names[j].removeprefix("finger_")
        for i in range(len(m.frames)):
            f = m.frames[i]
            rest = f.name.removeprefix("finger_")
            f.name = name + "_" + rest if rest != f.name else f"{name}:{f.name}"  # base_link: no clash
            m.frames[i] = f
        a = math.radians(angle)
        Rz = pin.utils.rotate("z", a)
        position = Rz @ np.array([0.1, -0.05945, 0.0]) + np.array([0.0, 0.0, 0.29])
        mount = pin.SE3(pin.utils.rotate("z", a + math.pi), position)
        base_to_finger = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.283]))  # finger_edu's base_link -> finger base
        out = pin.appendModel(out, m, 0, mount * base_to_finger.inverse())
    return out


def test_tip_radius_is_the_rounded_end_of_the_lower_link():
    r = trifinger.tip_radius()
    assert r == pytest.approx(0.0095, abs=1e-6)
    mesh = trimesh.load(example_robot_data_dir() / "robots/finger_edu_description/meshes/lower_link.stl", force="mesh")
    tip = np.array([0.0, -0.008, -0.16])
    v = np.asarray(mesh.vertices)
    below = v[v[:, 2] < tip[2]]
    assert len(below) > 50
    assert np.abs(np.linalg.norm(below - tip, axis=1) - r).max() < 2e-4  # a sphere about the tip frame


def test_the_hand_has_nine_prefixed_joints_at_the_motor_limit(hand):
    assert hand.n == 9
    assert hand.joint_names[:3] == (
        "finger0_base_to_upper_joint",
        "finger0_upper_to_middle_joint",
        "finger0_middle_to_lower_joint",
    )
    assert np.all(hand.effort_limits == pytest.approx(0.36))
    assert [t.radius for t in hand.fingertips.values()] == [pytest.approx(0.0095, abs=1e-6)] * 3


def test_jacobian_and_gravity_match_appended_models(hand, analysis):
    """``J`` and ``g`` of the generated URDF at the example's posture equal those of three
    finger_edu models joined by ``appendModel``; ``J^T x + g`` gives the 9 joint torques."""
    spec = analysis.spec
    posture = spec.matrices["posture"]
    model = appended_model()
    assert tuple(model.names[1:]) == hand.joint_names
    q = np.array([posture[j] for j in hand.joint_names])
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    g = pin.computeGeneralizedGravity(model, model.createData(), q)
    assert g == pytest.approx(np.asarray(spec.bounds.gravity), abs=1e-12)
    rows = []
    for c, contact in zip(spec.matrices["contacts"], spec.grasp.contacts):
        fid = model.getFrameId(f"{c['finger']}_tip_link")
        J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        r = np.asarray(c["point"]) - data.oMf[fid].translation
        Jp = J[:3] - pin.skew(r) @ J[3:]
        rows.append(contact.frame.T @ Jp)
    J = np.vstack(rows)
    assert J == pytest.approx(np.asarray(spec.bounds.jacobian), abs=1e-12)
    x = analysis.optimization.force
    tau = J.T @ x + g
    assert tau == pytest.approx(analysis.optimization.joint_torques, abs=1e-12)
    assert np.all(np.abs(tau) <= 0.36 + 1e-9)


def test_the_cube_is_held_with_its_weight(analysis):
    spec = analysis.spec
    assert analysis.existence.feasible and analysis.optimization.status == "optimal"
    x = analysis.optimization.force
    forces = np.array([c.frame @ xi for c, xi in zip(spec.grasp.contacts, spec.grasp.split(x))])
    assert forces.sum(axis=0) == pytest.approx([0.0, 0.0, 0.094 * 9.81], abs=1e-9)  # the fingers carry its weight
    assert analysis.optimization.check().ok()
    # the payload brackets the cube: more than its 94 g, far less than 20 times it
    assert 0.094 < analysis.payload.mass < 20 * 0.094
    assert analysis.payload.limiting_joints[0].endswith("upper_to_middle_joint")


def test_example_analyzes_with_matrices(capsys):
    assert main(["analyze", str(EXAMPLE), "--json", "--matrices", "--solver", "native"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["existence"]["feasible"] and len(out["optimization"]["joint_torques"]) == 9
    assert not [c for c in out["collisions"] if c["depth"] > 0]
