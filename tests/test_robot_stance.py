"""Stances of floating-base robots (Go2, TALOS): whole-body statics checked with Pinocchio's RNEA
and external forces (an independent route), weight balance, mirror symmetry, invariance under
rigid motions and yaw, the joint named by a payload's certificate, and the stance documents."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from handgrasp.cli import main
from handgrasp.core.analyze import analyze
from handgrasp.core.exceptions import InvalidInputError
from handgrasp.core.problems import OptimizationProblem
from handgrasp.hand.objects import Pose, rotation_from_rpy
from handgrasp.robot import Robot, Surface, analyze_stance, stance_at_posture
from handgrasp.solvers import get_solver

ROOT = Path(__file__).resolve().parents[1]
GO2_FEET = ["FL", "FR", "RL", "RR"]


@pytest.fixture(scope="module")
def go2() -> Robot:
    return Robot.from_name("go2")


@pytest.fixture(scope="module")
def talos() -> Robot:
    return Robot.from_name("talos")


def _optimum(stance):
    spec = stance.to_spec()
    r = get_solver("native").optimization(OptimizationProblem(spec.grasp, spec.bounds, spec.wrench))
    assert r.status == "optimal"
    return r.force


def _rnea_residual(stance, x) -> float:
    """``rnea(q, 0, 0, f_ext) - S^T tau`` relative to ``|rnea(q, 0, 0)|``, with the contact
    forces (and the loads) as Pinocchio external forces on their joints: zero on the base rows,
    the joint torques on the others."""
    robot, posture = stance.robot, stance.posture
    model = pin.Model(robot.model)
    model.gravity = pin.Motion(stance.gravity, np.zeros(3))
    data = model.createData()
    pin.forwardKinematics(model, data, posture.q)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]

    def add(link: str, p: np.ndarray, f: np.ndarray, torque: np.ndarray | None = None) -> None:
        joint = model.frames[model.getFrameId(link)].parentJoint
        oMi = data.oMi[joint]
        R, o = oMi.rotation, oMi.translation
        moment = np.cross(p - o, f) + (np.zeros(3) if torque is None else torque)
        fext[joint] += pin.Force(R.T @ f, R.T @ moment)

    for sc, c, xi in zip(stance.contacts, stance.grasp.contacts, stance.grasp.split(x)):
        f = c.frame @ xi[:3]
        add(sc.link, sc.point, f, c.normal * xi[3] if c.is_soft else None)
    for load in stance.loads:
        add(load.link, posture.placement(load.link).act(load.point), load.force)
    nv = model.nv
    lhs = pin.rnea(model, data, posture.q, np.zeros(nv), np.zeros(nv), fext)
    tau = np.zeros(nv)
    tau[robot.actuated_v] = stance.joint_torques(x)
    scale = np.linalg.norm(pin.rnea(model, model.createData(), posture.q, np.zeros(nv), np.zeros(nv)))
    return float(np.linalg.norm(lhs - tau) / scale)


def _random_posture_stance(robot: Robot, feet: list[str], seed: int):
    """A random posture near the SRDF one, random base pose, a tilted plane under each foot
    (through the foot's origin, feet taken as points): contacts by construction."""
    rng = np.random.default_rng(seed)
    values, _ = robot.values()
    values = np.clip(values + rng.uniform(-0.1, 0.1, robot.n), robot.lower_limits, robot.upper_limits)
    pose = Pose(rng.normal(size=3) * 0.1, rotation_from_rpy([0.0, 0.0, rng.uniform(-3, 3)]))
    posture = robot.at(dict(zip(robot.joint_names, values)), pose)
    surfaces, contacts = [], []
    for foot in feet:
        T = posture.placement(robot.foot(foot).link)
        if len(feet) == 2:  # soles: a plane under each, as the sole lies
            surfaces.append(Surface(f"s_{foot}", T.translation, T.rotation[:, 2]))
            contacts.append({"foot": foot, "surface": f"s_{foot}", "mu": 1.0})
        else:  # point feet: a tilted plane through each foot frame's origin
            n = np.array([0.0, 0.0, 1.0]) + rng.uniform(-0.3, 0.3, 3) * np.array([1, 1, 0])
            surfaces.append(Surface(f"s_{foot}", T.translation, n))
            contacts.append({"foot": foot, "surface": f"s_{foot}", "radius": 0.0, "mu": 1.0})
    return posture, surfaces, contacts


# ---------------------------------------------------------------------------------------------
# Whole-body statics


def test_go2_statics_at_the_optimum_match_rnea(go2):
    stance = stance_at_posture(go2.at(), GO2_FEET)
    assert [round(c.gap, 3) for c in stance.contacts] == [0.0] * 4  # feet on the ground at "standing"
    x = _optimum(stance)
    assert _rnea_residual(stance, x) < 1e-9
    # the vertical forces carry the weight
    assert stance.contact_forces(x)[:, 2].sum() == pytest.approx(go2.mass * 9.81, rel=1e-10)
    assert go2.mass == pytest.approx(16.085, abs=1e-6)


def test_talos_statics_with_a_payload_and_a_push_match_rnea(talos):
    stance = stance_at_posture(
        talos.at(),
        ["left", "right"],
        payload={"mass": 5.0, "link": "arm_left_7_link", "point": [0, 0, -0.1]},
        push={"force": [20.0, 5.0, 0.0], "link": "torso_2_link", "point": [0.1, 0.0, 0.2]},
    )
    assert len(stance.contacts) == 8  # four sole corners per foot
    x = _optimum(stance)
    assert _rnea_residual(stance, x) < 1e-9
    f = stance.contact_forces(x)
    assert f[:, 2].sum() == pytest.approx((talos.mass + 5.0) * 9.81, rel=1e-9)
    assert f[:, :2].sum(axis=0) == pytest.approx([-20.0, -5.0], abs=1e-7)


def test_soft_contacts_match_rnea(go2, talos):
    """Soft point feet (sfce): the torsion rows included. A sole as one soft contact has no
    moment about its tangent axes: TALOS's CoM, 5 mm in front of the two sole centres, is then
    out of reach (a certificate proves it), which the four corners hold."""
    stance = stance_at_posture(go2.at(), [{"foot": f, "model": "sfce", "mu": 0.7, "mu_t": 0.01} for f in GO2_FEET])
    assert stance.grasp.m == 16
    assert _rnea_residual(stance, _optimum(stance)) < 1e-9
    soft = [{"foot": f, "model": "sfce", "mu": 0.8, "mu_t": 0.02} for f in ("left", "right")]
    a = analyze_stance(stance_at_posture(talos.at(), soft), "native", friction=False)
    assert not a.can_stand and a.analysis.existence.verify_certificate() and a.limiting_joints == ()


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("name", ["go2", "talos"])
def test_random_postures_match_rnea(go2, talos, name, seed):
    robot = {"go2": go2, "talos": talos}[name]
    feet = GO2_FEET if name == "go2" else ["left", "right"]
    posture, surfaces, contacts = _random_posture_stance(robot, feet, seed)
    stance = stance_at_posture(posture, contacts, surfaces=surfaces, effort_limits=1e4)
    x = _optimum(stance)
    assert _rnea_residual(stance, x) < 1e-9


# ---------------------------------------------------------------------------------------------
# Symmetry and frames


def test_symmetric_go2_gives_mirror_symmetric_forces(go2):
    """The SRDF posture is left-right symmetric; with spherical feet about the foot frames (the
    collision mesh is not mirrored) the forces are mirror images: (fx, fy, fz) -> (fx, -fy, fz)."""
    stance = stance_at_posture(go2.at(), [{"foot": f, "radius": 0.0226} for f in GO2_FEET])
    f = stance.contact_forces(_optimum(stance))
    mirror = np.diag([1.0, -1.0, 1.0])
    scale = np.abs(f).max()
    for left, right in ((0, 1), (2, 3)):
        assert np.abs(f[left] - mirror @ f[right]).max() < 1e-6 * scale
    tau = stance.joint_torques(_optimum(stance))
    names = go2.joint_names
    for j, name in enumerate(names):
        if name.startswith(("FL", "RL")):
            k = names.index(name.replace("L_", "R_", 1))
            sign = -1.0 if "hip" in name else 1.0  # hip joints turn about x: mirrored torque flips
            assert tau[j] == pytest.approx(sign * tau[k], abs=1e-6 * np.abs(tau).max())


def _answers(stance):
    a = analyze_stance(stance, "native", friction=False)
    opt = a.analysis.optimization
    return {
        "objective": opt.objective,
        "tau": stance.joint_torques(opt.force),
        "payload": a.analysis.payload.mass,
        "push": a.push.mass if a.push is not None else None,
        "normals": stance.grasp.normal_forces(opt.force),
    }


def _same(a, b, rtol=1e-6):
    assert a["objective"] == pytest.approx(b["objective"], rel=rtol)
    assert a["tau"] == pytest.approx(b["tau"], rel=rtol, abs=rtol * np.abs(b["tau"]).max())
    assert a["payload"] == pytest.approx(b["payload"], rel=rtol)
    assert a["normals"] == pytest.approx(b["normals"], rel=rtol, abs=rtol * b["normals"].max())
    if b["push"] is not None:
        assert a["push"] == pytest.approx(b["push"], rel=rtol)


def test_rigid_motion_of_robot_and_ground_changes_no_answer(go2):
    stance = stance_at_posture(go2.at(), GO2_FEET, push={"direction": [0, 1, 0]})
    R = rotation_from_rpy([0.4, -0.7, 1.1])
    t = np.array([0.3, -1.2, 2.0])
    moved = stance.moved(R, t)
    push = {"direction": (R @ [0, 1, 0]).tolist()}
    other = stance_at_posture(
        moved["posture"], GO2_FEET, surfaces=moved["surfaces"], gravity=moved["gravity"], push=push
    )
    _same(_answers(other), _answers(stance))


def test_yaw_of_the_robot_changes_no_answer(talos):
    stance = stance_at_posture(talos.at(), ["left", "right"], push={"direction": [1, 0, 0]})
    pose = talos.at().base_pose
    R = rotation_from_rpy([0.0, 0.0, 0.8])
    yawed = talos.at("half_sitting", Pose(R @ pose.position + [0.5, 0.2, 0.0], R @ pose.rotation))
    other = stance_at_posture(yawed, ["left", "right"], push={"direction": (R @ [1, 0, 0]).tolist()})
    _same(_answers(other), _answers(stance))


# ---------------------------------------------------------------------------------------------
# Limits and certificates


def test_payload_a_joint_cannot_carry_names_it_and_raising_it_alone_helps(go2):
    limits = {"FL_calf_joint": 20.0}  # the payload capacity drops from 132 kg to 101 kg
    doc_payload = {"mass": 115.0}
    low = analyze_stance(
        stance_at_posture(go2.at(), GO2_FEET, payload=doc_payload, effort_limits=limits), "native", friction=False
    )
    assert not low.can_stand
    assert low.limiting_joints[0] == "FL_calf_joint"
    assert low.analysis.existence.verify_certificate()
    raised = analyze_stance(
        stance_at_posture(go2.at(), GO2_FEET, payload=doc_payload, effort_limits={"FL_calf_joint": 45.43}),
        "native",
        friction=False,
    )
    assert raised.can_stand
    # the payload on the base is limited by that joint too, and brackets the verdicts
    cap = low.analysis.payload
    assert 0.0 < cap.mass < 115.0 < raised.analysis.payload.mass
    assert low.payload_limiting[0][0] == "FL_calf_joint upper"


def test_single_support_at_half_sitting_fails_on_the_support_not_a_joint(talos):
    a = analyze_stance(stance_at_posture(talos.at(), ["left"]), "native", friction=False)
    assert not a.can_stand and a.limiting_joints == ()
    assert a.analysis.existence.verify_certificate()


def test_least_friction_brackets_existence(go2):
    """A sideways push needs friction: the reported least mu stands, 0.99 of it does not."""
    stance = stance_at_posture(go2.at(), GO2_FEET, push={"force": [0.0, 30.0, 0.0]})
    a = analyze_stance(stance, "native")
    mu = a.friction.mu
    assert a.friction.status == "optimal" and 0.05 < mu < 1.0
    spec = stance.to_spec()
    solver = get_solver("native")
    from handgrasp.core.problems import ExistenceProblem

    assert solver.existence(ExistenceProblem(spec.grasp.with_friction(mu), spec.bounds, spec.wrench)).feasible
    assert not solver.existence(
        ExistenceProblem(spec.grasp.with_friction(0.99 * mu), spec.bounds, spec.wrench)
    ).feasible
    # all the horizontal force comes from friction: 30 N over m g at the least mu is a lower bound
    assert mu >= 30.0 / (go2.mass * 9.81) - 1e-9


# ---------------------------------------------------------------------------------------------
# Errors and documents


def test_errors_name_the_field(go2):
    with pytest.raises(InvalidInputError, match=r"contacts\[0\]\.foot.*unknown foot"):
        stance_at_posture(go2.at(), ["nose"])
    with pytest.raises(InvalidInputError, match=r"contacts\[0\]\.foot.*above surface 'ground'"):
        stance_at_posture(go2.at("standing", Pose(np.array([0, 0, 0.4]))), ["FL", "FR"])
    with pytest.raises(InvalidInputError, match="unknown SRDF state"):
        go2.at("sitting")
    with pytest.raises(InvalidInputError, match=r"effort_limits\.nope"):
        stance_at_posture(go2.at(), GO2_FEET, effort_limits={"nope": 1.0})


@pytest.mark.parametrize("name", ["go2_stand", "talos_stand", "talos_single_support"])
def test_examples_analyze_with_matrices(capsys, name):
    path = ROOT / "examples" / "robots" / f"{name}.yaml"
    assert main(["analyze", str(path), "--json", "--matrices", "--solver", "native"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["stance"]["can_stand"] is True
    assert out["existence"]["feasible"] is True
    for key in ("robot", "posture", "contacts", "grasp_map", "jacobian", "gravity_torques"):
        assert key in out
    assert set(out["robot"]) >= {"urdf", "base_pose"} and len(out["robot"]["base_pose"]["orientation"]) == 4
    c = out["contacts"][0]
    assert set(c) >= {"link", "point", "frame", "model", "mu"}
    frame = np.array(c["frame"])
    assert frame[:, 2] == pytest.approx([0.0, 0.0, 1.0])  # n, the ground's normal, is the third column
    opt = out["optimization"]
    assert len(opt["joint_torques"]) == len(opt["joint_names"]) == len(out["gravity_torques"])
    # tau = J^T x + g from the printed matrices
    tau = np.array(out["jacobian"]).T @ np.array(opt["force"]) + np.array(out["gravity_torques"])
    assert tau == pytest.approx(opt["joint_torques"], abs=1e-9)
    assert out["stance"]["push"]["force"] > 0


def test_stance_document_errors(tmp_path, capsys):
    doc = yaml.safe_load((ROOT / "examples" / "robots" / "go2_stand.yaml").read_text())
    doc["contacts"][0]["foot"] = "FX"
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    assert main(["analyze", str(path)]) == 2
    assert "contacts[0].foot" in capsys.readouterr().err
    doc = {"robot": "go2", "feet": GO2_FEET, "surfaces": {"ground": {"height": 0.0}}, "wing": 1}
    path.write_text(yaml.safe_dump(doc))
    assert main(["analyze", str(path)]) == 2
    assert "wing: unknown key" in capsys.readouterr().err


def test_stance_spec_goes_through_plain_analyze(go2, tmp_path):
    """``load_grasp_file`` reads a stance into a spec that ``analyze`` answers unchanged."""
    from handgrasp.files.grasp_file import load_grasp_file

    spec = load_grasp_file(ROOT / "examples" / "robots" / "go2_stand.yaml")
    a = analyze(spec, "native", payload=True)
    assert a.existence.feasible and a.payload is not None and a.payload.mass > 50


@pytest.mark.parametrize("name", ["go2_stand", "talos_stand", "talos_single_support"])
def test_examples_match_rnea(name):
    from handgrasp.files.stance_document import load_stance_file

    stance, _ = load_stance_file(ROOT / "examples" / "robots" / f"{name}.yaml")
    assert _rnea_residual(stance, _optimum(stance)) < 1e-9


def test_native_and_cvxpy_agree_on_a_stance():
    """The reference backend (the paper's LMI form on Clarabel) gives the same optimum, payload and
    push as the native solver for TALOS in single support."""
    from handgrasp.files.stance_document import load_stance_file

    stance, _ = load_stance_file(ROOT / "examples" / "robots" / "talos_single_support.yaml")
    native = analyze_stance(stance, "native", friction=False)
    ref = analyze_stance(stance, "cvxpy", friction=False)
    assert ref.analysis.optimization.objective == pytest.approx(native.analysis.optimization.objective, rel=1e-6)
    assert ref.analysis.payload.mass == pytest.approx(native.analysis.payload.mass, rel=1e-6)
    assert ref.push.mass == pytest.approx(native.push.mass, rel=1e-6)
    assert ref.payload_limiting[0][0] == native.payload_limiting[0][0] == "leg_left_2_joint upper"
