"""A hand grasping an object: J, g(q), tau against Pinocchio by independent routes; rigid-motion
invariance; the effort bound and its certificate; hand grasp documents and their errors."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from handgrasp.core.exceptions import InvalidInputError
from handgrasp.core.grasp import compute_grasp_map
from handgrasp.core.solve import check_existence, optimize_forces
from handgrasp.files.hand_document import spec_from_hand_document
from handgrasp.hand.contact_ik import solve_contact_ik
from handgrasp.hand.hand_grasp import (
    HandGrasp,
    grasp_at_posture,
    joint_torque_report,
)
from handgrasp.hand.model import Hand, HandPosture, load_hand
from handgrasp.hand.objects import Pose, Sphere, rotation_from_rpy

REPO = Path(__file__).resolve().parent.parent
THREE_FINGER_URDF = REPO / "handgrasp" / "hand" / "urdf" / "three_finger_hand.urdf"

ALLEGRO_SPHERE = {"type": "sphere", "radius": 0.04, "position": [0.08, 0.0, 0.06]}
ALLEGRO_ROUGH = {
    **{f"joint_{k}.0": 0.0 for k in (0, 4, 8)},
    **{f"joint_{k}.0": 0.6 for k in (1, 2, 3, 5, 6, 7, 9, 10, 11)},
    "joint_12.0": 1.0,
    "joint_13.0": 0.6,
    "joint_14.0": 0.5,
    "joint_15.0": 0.5,
}

#: Finite differences: central, step 1e-6 rad. Truncation ~ h^2 |p'''| ~ 1e-13 m/rad,
#: rounding ~ 1e-16 / h ~ 1e-10; measured errors are below 3e-10 (see the asserts).
FD_STEP = 1e-6
FD_TOL = 2e-9


# both backends are required dependencies: an import error fails here instead of skipping the
# solver checks below (their ``if SOLVERS`` guards are always true)
for _module in ("handgrasp.solvers.native.solver", "handgrasp.solvers.cvxpy_backend"):
    importlib.import_module(_module)
SOLVERS = ["native", "cvxpy"]
SOLVER = SOLVERS[0]


@pytest.fixture(scope="module")
def three() -> Hand:
    return load_hand("three_finger_hand")


@pytest.fixture(scope="module")
def curled(three: Hand) -> tuple[HandPosture, Sphere]:
    """The three-finger hand curled around a sphere (contact IK from 0.3 rad everywhere)."""
    obj = Sphere(0.035, pose=Pose([0.005, 0.002, 0.10]), mass=0.05, center_of_mass=[0.004, -0.003, 0.002])
    result = solve_contact_ik(three, {j: 0.3 for j in three.joint_names}, obj)
    assert result.success
    return result.posture, obj


@pytest.fixture(scope="module")
def allegro_grasp() -> HandGrasp:
    hand = load_hand("allegro_right_hand")
    obj = Sphere(0.04, pose=Pose(ALLEGRO_SPHERE["position"]), mass=0.1)
    result = solve_contact_ik(hand, ALLEGRO_ROUGH, obj)
    assert result.success
    contacts = [{"finger": f, "model": "sfce", "mu": 0.5, "mu_t": 0.005} for f in hand.fingers]
    return grasp_at_posture(result.posture, obj, contacts)


def _curled_grasp(curled: tuple[HandPosture, Sphere], **options: object) -> HandGrasp:
    posture, obj = curled
    contacts = [
        {"finger": "f0", "model": "pcwf", "mu": 0.6},
        {"finger": "f1", "model": "sfce", "mu": 0.5, "mu_t": 0.004},
        {"finger": "f2", "model": "sfcl", "mu": 0.7, "mu_t": 0.003},
    ]
    return grasp_at_posture(posture, obj, contacts, **options)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# Independent routes: finite differences and Pinocchio's RNEA


def _fd_jacobian(hg: HandGrasp) -> np.ndarray:
    """J by central differences of the contact points (fixed on the tip links) and of the tip
    links' orientations, stepping each joint with pin.integrate."""
    hand, q0 = hg.posture.hand, np.array(hg.posture.q)
    model = hand.model
    data = model.createData()

    def placements(q: np.ndarray) -> list[pin.SE3]:
        pin.framesForwardKinematics(model, data, q)
        return [pin.SE3(data.oMf[model.getFrameId(lc.frame)]) for lc in hg.located]

    base = placements(q0)
    local_points = [T.actInv(lc.point) for T, lc in zip(base, hg.located)]
    columns = []
    for j in range(model.nv):
        dv = np.zeros(model.nv)
        dv[j] = FD_STEP
        plus, minus = placements(pin.integrate(model, q0, dv)), placements(pin.integrate(model, q0, -dv))
        column = []
        for i, c in enumerate(hg.grasp.contacts):
            dp = (plus[i].act(local_points[i]) - minus[i].act(local_points[i])) / (2 * FD_STEP)
            column.extend(c.frame.T @ dp)
            if c.is_soft:  # world-aligned angular velocity from the orientation change
                w = pin.log3(plus[i].rotation @ minus[i].rotation.T) / (2 * FD_STEP)
                column.append(c.normal @ w)
        columns.append(column)
    return np.array(columns).T


def test_jacobian_matches_finite_differences(curled: tuple[HandPosture, Sphere], allegro_grasp: HandGrasp) -> None:
    for hg in (_curled_grasp(curled), allegro_grasp):
        J_fd = _fd_jacobian(hg)
        assert hg.jacobian.shape == (hg.grasp.m, hg.posture.hand.n)
        err = np.abs(hg.jacobian - J_fd).max()
        assert err < FD_TOL, err
        assert np.abs(hg.jacobian).max() > 1e-2  # not trivially zero


def _model_with_gravity(hand: Hand, gravity: np.ndarray) -> pin.Model:
    model = pin.buildModelFromUrdf(str(hand.urdf_path))
    model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
    return model


def test_gravity_torques_match_rnea(curled: tuple[HandPosture, Sphere], allegro_grasp: HandGrasp) -> None:
    gravity = np.array([1.5, -2.0, -9.0])
    for hg in (_curled_grasp(curled, gravity=gravity), allegro_grasp):
        model = _model_with_gravity(hg.posture.hand, hg.gravity)
        zero = np.zeros(model.nv)
        g_rnea = pin.rnea(model, model.createData(), np.array(hg.posture.q), zero, zero)
        np.testing.assert_allclose(hg.gravity_torques, g_rnea, rtol=0, atol=1e-12)
        assert np.abs(g_rnea).max() > 1e-3


def _tau_by_rnea(hg: HandGrasp, x: np.ndarray) -> np.ndarray:
    """rnea(q, 0, 0, fext) with the force on each finger, -(force on the object), applied at the
    contact point and expressed as a pin.Force in its tip link's parent joint LOCAL frame."""
    hand = hg.posture.hand
    model = _model_with_gravity(hand, hg.gravity)
    data = model.createData()
    q = np.array(hg.posture.q)
    pin.forwardKinematics(model, data, q)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for c, lc, xi in zip(hg.grasp.contacts, hg.located, hg.grasp.split(x)):
        f_world = -(c.frame @ xi[:3])
        m_world = -xi[3] * c.normal if c.is_soft else np.zeros(3)
        joint = model.frames[model.getFrameId(lc.frame)].parentJoint
        oMi = data.oMi[joint]
        R, o = oMi.rotation, oMi.translation
        fext[joint] += pin.Force(R.T @ f_world, R.T @ (np.cross(lc.point - o, f_world) + m_world))
    zero = np.zeros(model.nv)
    return pin.rnea(model, data, q, zero, zero, fext)


def test_joint_torques_match_rnea_with_contact_forces(
    curled: tuple[HandPosture, Sphere], allegro_grasp: HandGrasp
) -> None:
    rng = np.random.default_rng(7)
    for hg in (_curled_grasp(curled, gravity=[0.3, 0.0, -9.81]), allegro_grasp):
        x = rng.normal(size=hg.grasp.m)
        tau = hg.bounds.joint_torques(x)
        np.testing.assert_allclose(tau, _tau_by_rnea(hg, x), rtol=0, atol=1e-12)
        report = joint_torque_report(hg.to_spec(), x)
        assert [r.joint for r in report] == list(hg.posture.hand.joint_names)
        np.testing.assert_allclose([r.torque for r in report], tau, atol=0)


@pytest.mark.skipif(not SOLVERS, reason="no solver backend installed yet")
def test_optimal_torques_match_rnea(allegro_grasp: HandGrasp) -> None:
    spec = allegro_grasp.to_spec()
    result = optimize_forces(spec.grasp, spec.wrench, spec.bounds, solver=SOLVER)
    assert result.status == "optimal"
    np.testing.assert_allclose(result.joint_torques, _tau_by_rnea(allegro_grasp, result.force), atol=1e-10)
    report = joint_torque_report(spec, result.force)
    for r in report:
        assert r.usage == pytest.approx(abs(r.torque) / 15.0)
        assert r.usage <= 1.0


# ---------------------------------------------------------------------------------------------
# The straight three-finger grasp, by hand


def test_straight_fingers_by_hand(three: Hand) -> None:
    """Fingers straight (q = 0) around a sphere of radius 0.03 m centred 0.12 m up: each contact
    at the tip's height, normal towards the axis. For f0 the contact frame is t1 = y,
    t2 = n x t1 = -z, n = -x, and joint k at height z_k moves the contact point by
    (-(0.12 - z_k), 0, -0.01) per rad: J rows (0, 0.01, 0.12 - z_k), z = 0, 0.05, 0.09."""
    obj = Sphere(0.03, pose=Pose([0.0, 0.0, 0.12]), mass=0.1)
    hg = grasp_at_posture(three.at(np.zeros(9)), obj, ["f0", "f1", "f2"])
    np.testing.assert_allclose(hg.jacobian[:3, :3], [[0, 0, 0], [0.01, 0.01, 0.01], [0.12, 0.07, 0.03]], atol=1e-12)
    np.testing.assert_allclose(hg.jacobian[:3, 3:], 0.0, atol=0)
    for k, lc in enumerate(hg.located):
        th = 2 * np.pi * k / 3
        np.testing.assert_allclose(lc.normal, [-np.cos(th), -np.sin(th), 0], atol=1e-12)
        np.testing.assert_allclose(lc.point, [0.03 * np.cos(th), 0.03 * np.sin(th), 0.12], atol=1e-12)
        assert abs(lc.gap) < 1e-12
    np.testing.assert_allclose(hg.wrench, [0, 0, 0.1 * 9.81, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(hg.gravity_torques, 0.0, atol=1e-12)
    # G is compute_grasp_map of the same contacts, positions about the sphere's centre
    np.testing.assert_array_equal(hg.grasp.G, compute_grasp_map(hg.grasp.contacts))
    np.testing.assert_allclose(hg.grasp.contacts[0].position, [0.03, 0, 0], atol=1e-12)
    if SOLVERS:  # by symmetry: every finger lifts m g / 3, tau_k = (0.12 - z_k) N - 0.01 m g / 3
        result = optimize_forces(hg.grasp, hg.wrench, hg.bounds, solver=SOLVER)
        x = result.force
        N, T = x[2], -x[1]
        assert T == pytest.approx(0.1 * 9.81 / 3, rel=1e-6)
        np.testing.assert_allclose(x[[2, 5, 8]], N, rtol=1e-6)
        np.testing.assert_allclose(
            result.joint_torques[:3], [0.12 * N - 0.01 * T, 0.07 * N - 0.01 * T, 0.03 * N - 0.01 * T], rtol=1e-6
        )


def test_grasp_map_and_weight(curled: tuple[HandPosture, Sphere]) -> None:
    posture, obj = curled
    gravity = np.array([0.5, 0.2, -9.7])
    hg = _curled_grasp(curled, gravity=gravity, external_wrench=[0.1, 0, 0, 0, 0.002, 0])
    for c, lc in zip(hg.grasp.contacts, hg.located):
        np.testing.assert_allclose(c.position, lc.point - obj.pose.position, atol=1e-15)
        np.testing.assert_allclose(c.normal, lc.normal, atol=1e-15)
    np.testing.assert_allclose(hg.grasp.G, compute_grasp_map(hg.grasp.contacts), atol=0)
    weight = 0.05 * gravity
    expected = -np.concatenate([weight, np.cross(obj.pose.rotation @ np.array([0.004, -0.003, 0.002]), weight)])
    expected -= [0.1, 0, 0, 0, 0.002, 0]
    np.testing.assert_allclose(hg.wrench, expected, atol=1e-15)


# ---------------------------------------------------------------------------------------------
# Rigid motion of the whole scene


def _mounted_urdf(tmp_path: Path, xyz: tuple[float, ...], rpy: tuple[float, ...]) -> Path:
    """The three-finger hand under a new root link, its palm at T = (xyz, rpy) in it."""
    text = THREE_FINGER_URDF.read_text()
    mount = (
        '<link name="world"/>\n<joint name="mount" type="fixed"><parent link="world"/><child link="palm"/>'
        f'<origin xyz="{" ".join(map(repr, xyz))}" rpy="{" ".join(map(repr, rpy))}"/></joint>\n'
    )
    path = tmp_path / "mounted.urdf"
    path.write_text(text.replace('<robot name="three_finger_hand">', '<robot name="three_finger_hand">\n' + mount))
    return path


@pytest.mark.skipif(not SOLVERS, reason="no solver backend installed yet")
def test_answers_unchanged_by_a_rigid_motion(tmp_path: Path, three: Hand, curled: tuple[HandPosture, Sphere]) -> None:
    xyz, rpy = (0.3, -0.2, 0.5), (0.4, -0.7, 1.1)
    R, p = rotation_from_rpy(rpy), np.array(xyz)
    T = Pose(p, R)
    mounted = Hand(_mounted_urdf(tmp_path, xyz, rpy), fingertips={f: f"{f}_tip" for f in three.fingers})
    assert mounted.joint_names == three.joint_names
    posture, obj = curled
    gravity = np.array([0.0, 0.0, -9.81])
    moved_obj = obj.moved(T.compose(obj.pose))
    moved_posture = mounted.at(posture.as_dict())
    a = _curled_grasp(curled, gravity=gravity, force_bounds=[-5, 5])
    b = _curled_grasp((moved_posture, moved_obj), gravity=R @ gravity, force_bounds=[-5, 5])  # type: ignore[arg-type]
    np.testing.assert_allclose(b.gravity_torques, a.gravity_torques, atol=1e-12)
    for ca, cb, la, lb in zip(a.grasp.contacts, b.grasp.contacts, a.located, b.located):
        np.testing.assert_allclose(lb.point, T.transform_point(la.point), atol=1e-12)
        np.testing.assert_allclose(cb.normal, R @ ca.normal, atol=1e-12)
        assert lb.gap == pytest.approx(la.gap, abs=1e-12)
    # J in base-frame axes (R_i J_i) rotates with the scene; torsion rows are unchanged
    for i, (ca, cb) in enumerate(zip(a.grasp.contacts, b.grasp.contacts)):
        o = a.grasp.offsets[i]
        np.testing.assert_allclose(cb.frame @ b.jacobian[o : o + 3], R @ (ca.frame @ a.jacobian[o : o + 3]), atol=1e-12)
        if ca.is_soft:
            np.testing.assert_allclose(b.jacobian[o + 3], a.jacobian[o + 3], atol=1e-12)
    np.testing.assert_allclose(b.wrench, np.concatenate([R @ a.wrench[:3], R @ a.wrench[3:]]), atol=1e-12)
    # the answers: same margin, same optimal objective and joint torques
    sa, sb = a.to_spec(), b.to_spec()
    ea = check_existence(sa.grasp, sa.wrench, sa.bounds, solver=SOLVER)
    eb = check_existence(sb.grasp, sb.wrench, sb.bounds, solver=SOLVER)
    assert ea.feasible and eb.feasible
    assert eb.margin == pytest.approx(ea.margin, rel=1e-6, abs=1e-9)
    oa = optimize_forces(sa.grasp, sa.wrench, sa.bounds, solver=SOLVER)
    ob = optimize_forces(sb.grasp, sb.wrench, sb.bounds, solver=SOLVER)
    assert ob.objective == pytest.approx(oa.objective, rel=1e-6, abs=1e-9)
    np.testing.assert_allclose(ob.joint_torques, oa.joint_torques, rtol=1e-5, atol=1e-7)


# ---------------------------------------------------------------------------------------------
# The effort bound matters


@pytest.mark.parametrize("solver", SOLVERS or ["native"])
def test_effort_bound_blocks_payload_and_certificate_names_joint(three: Hand, solver: str) -> None:
    """Straight fingers, a 0.1 kg sphere, mu = 0.5. With the URDF's limits each finger needs
    tau_1 ~ 0.37 N m of the 1 N m available. Two fingers 120 degrees apart cannot hold a sphere
    with mu = 0.5 (the chord makes 30 > atan 0.5 = 26.6 degrees with the normals), so f0 must
    press: with f0_j1 limited to 0.02 N m the payload becomes infeasible."""
    if solver not in SOLVERS:
        pytest.skip("no solver backend installed yet")
    obj = Sphere(0.03, pose=Pose([0.0, 0.0, 0.12]), mass=0.1)
    posture = three.at(np.zeros(9))
    contacts = [{"finger": f, "mu": 0.5} for f in three.fingers]
    generous = grasp_at_posture(posture, obj, contacts).to_spec()
    ok = check_existence(generous.grasp, generous.wrench, generous.bounds, solver=solver)
    assert ok.feasible and ok.margin > 0
    tight = grasp_at_posture(posture, obj, contacts, effort_limits={"f0_j1": 0.02}).to_spec()
    no = check_existence(tight.grasp, tight.wrench, tight.bounds, solver=solver)
    assert not no.feasible and no.margin < 0
    assert no.certificate is not None and no.verify_certificate(1e-7)
    top = no.certificate.active_bounds(tight.bounds, tight.grasp.m)
    j = three.joint_index("f0_j1")
    assert top[0][0] == f"tau_upper[{j}]"
    assert tight.joint_names is not None and tight.joint_names[j] == "f0_j1"
    assert all(nu < 1e-3 * top[0][1] for _, nu in top[1:])  # the others are residue (native ~1.5e-4)


def test_joint_torque_report_usage(three: Hand) -> None:
    obj = Sphere(0.03, pose=Pose([0.0, 0.0, 0.12]))
    hg = grasp_at_posture(three.at(np.zeros(9)), obj, ["f0", "f1", "f2"], effort_limits={"f2_j3": 0.0})
    # every finger presses 2 N along its normal and lifts 1 N: x_i = R_i^T (2 n_i + 1 z)
    x = np.concatenate([c.frame.T @ (2 * c.normal + [0, 0, 1.0]) for c in hg.grasp.contacts])
    report = {r.joint: r for r in joint_torque_report(hg, x)}
    assert report["f0_j1"].torque == pytest.approx(0.12 * 2 - 0.01)
    assert report["f0_j1"].usage == pytest.approx((0.12 * 2 - 0.01) / 1.0)
    assert report["f1_j2"].usage == pytest.approx((0.07 * 2 - 0.01) / 0.6)
    assert report["f2_j3"].usage == float("inf")  # a joint with no effort at all
    assert json.dumps([r.to_json() for r in report.values()])


# ---------------------------------------------------------------------------------------------
# Hand grasp documents


def _allegro_doc() -> dict:
    return {
        "hand": "allegro_right_hand",
        "posture": dict(ALLEGRO_ROUGH),
        "object": {**ALLEGRO_SPHERE, "orientation": [0, 0, 0, 1], "mass": 0.1},
        "contacts": [
            {"finger": f, "model": "sfce", "mu": 0.5, "mu_t": 0.005} for f in ("index", "middle", "ring", "thumb")
        ],
        "ik": True,
        "gravity": [0, 0, -9.81],
        "force_bounds": [-20, 20],
    }


def test_allegro_document(tmp_path: Path) -> None:
    spec = spec_from_hand_document(_allegro_doc(), tmp_path)
    hand = load_hand("allegro_right_hand")
    assert spec.joint_names == hand.joint_names
    assert spec.grasp.k == 4 and spec.grasp.m == 16
    assert spec.bounds.jacobian is not None and spec.bounds.jacobian.shape == (16, 16)
    np.testing.assert_array_equal(spec.bounds.effort_upper, 15.0)
    np.testing.assert_array_equal(spec.bounds.effort_lower, -15.0)
    np.testing.assert_allclose(spec.wrench, [0, 0, 0.981, 0, 0, 0], atol=1e-15)
    m = spec.matrices
    assert set(m) >= {"grasp_map", "jacobian", "gravity_torques", "contacts"}
    assert [c["finger"] for c in m["contacts"]] == ["index", "middle", "ring", "thumb"]
    assert all(abs(c["gap"]) < 1e-4 for c in m["contacts"])
    json.dumps(m)
    if SOLVERS:
        result = check_existence(spec.grasp, spec.wrench, spec.bounds, solver=SOLVER)
        assert result.feasible


def test_document_with_urdf_path_and_overrides(tmp_path: Path) -> None:
    (tmp_path / "hands").mkdir()
    (tmp_path / "hands" / "hand.urdf").write_text(THREE_FINGER_URDF.read_text())
    doc = {
        "hand": {
            "urdf": "hands/hand.urdf",
            "fingertips": {"a": {"frame": "f0_tip"}, "b": "f1_tip", "c": {"frame": "f2_tip", "radius": 0.01}},
        },
        "posture": [0.0] * 9,
        "object": {"type": "sphere", "radius": 0.03, "position": [0, 0, 0.12], "mass": 0.1},
        "fingers": [{"finger": "a"}, {"finger": "b", "mu": 0.8}, {"finger": "c"}],
        "effort_limits": {"f0_j1": 0.5},
        "external_wrench": [0, 0, 0, 0, 0, 0.01],
    }
    spec = spec_from_hand_document(doc, tmp_path)
    assert spec.bounds.effort_upper is not None and spec.bounds.effort_upper[0] == 0.5
    assert spec.grasp.contacts[1].mu == 0.8
    np.testing.assert_allclose(spec.wrench, [0, 0, 0.981, 0, 0, -0.01], atol=1e-15)


def _three_doc(**changes: object) -> dict:
    doc = {
        "hand": "three_finger_hand",
        "posture": {j: 0.0 for j in ("f0_j1", "f0_j2", "f0_j3", "f1_j1", "f1_j2", "f1_j3", "f2_j1", "f2_j2", "f2_j3")},
        "object": {"type": "sphere", "radius": 0.03, "position": [0, 0, 0.12], "mass": 0.1},
        "contacts": [{"finger": "f0"}, {"finger": "f1"}, {"finger": "f2"}],
    }
    doc.update(changes)
    return doc


def _error(doc: dict, tmp_path: Path) -> InvalidInputError:
    with pytest.raises(InvalidInputError) as err:
        spec_from_hand_document(doc, tmp_path)
    return err.value


def test_document_errors_name_the_field(tmp_path: Path) -> None:
    (tmp_path / "broken.urdf").write_text("<robot name='broken'><link name='a'>")
    err = _error(_three_doc(hand={"urdf": "broken.urdf"}), tmp_path)
    assert err.field == "hand.urdf" and "XML" in err.reason

    err = _error(
        _three_doc(
            hand={"urdf": str(THREE_FINGER_URDF), "fingertips": {"f0": {"frame": "fingertip_0", "radius": 0.01}}}
        ),
        tmp_path,
    )
    assert err.field == "hand.fingertips.f0.frame" and "f0_tip" in str(err)

    err = _error(_three_doc(posture=[0.0] * 8), tmp_path)
    assert err.field == "posture" and "9" in err.reason

    posture = _three_doc()["posture"]
    err = _error(_three_doc(posture={**posture, "f0_j4": 0.1}), tmp_path)
    assert err.field == "posture.f0_j4" and "f0_j1" in err.reason

    err = _error(_three_doc(posture={**posture, "f1_j1": 1.7}), tmp_path)
    assert err.field == "posture.f1_j1" and err.value == 1.7 and "[-0.3, 1.5]" in err.reason

    err = _error(_three_doc(object={"type": "sphere", "radius": 0.025, "position": [0, 0, 0.12]}), tmp_path)
    assert err.field == "contacts[0].finger" and err.value == "f0" and "gap 0.005 m" in err.reason

    err = _error(_three_doc(contacts=[{"finger": "f0"}, {"finger": "thumb"}]), tmp_path)
    assert err.field == "contacts[1].finger" and "f0, f1, f2" in err.reason

    err = _error(_three_doc(contacts=[{"finger": "f0", "model": "sfce", "mu": 0.5}]), tmp_path)
    assert err.field == "contacts[0].mu_t"

    err = _error(_three_doc(contacts=[{"finger": "f0", "mu": -1}]), tmp_path)
    assert err.field == "contacts[0].mu"

    err = _error(_three_doc(hand="robotiq_3f"), tmp_path)
    assert err.field == "hand" and "allegro_right_hand" in err.reason

    err = _error(_three_doc(gravity=[0, -9.81]), tmp_path)
    assert err.field == "gravity"

    err = _error(_three_doc(wrench=[0, 0, 1]), tmp_path)
    assert err.field == "wrench"

    err = _error(_three_doc(effort_limits={"f0_j9": 1.0}), tmp_path)
    assert err.field == "effort_limits.f0_j9"

    err = _error(_three_doc(mass=0.1), tmp_path)
    assert err.field == "mass" and "object" in err.reason

    err = _error({k: v for k, v in _three_doc().items() if k != "object"}, tmp_path)
    assert err.field == "object"

    # ik that cannot reach: the message names the finger and its gap
    far = {"type": "sphere", "radius": 0.02, "position": [0, 0, 0.5]}
    err = _error(_three_doc(object=far, ik=True), tmp_path)
    assert err.field == "ik" and "f0 (gap" in err.reason


def test_document_ik_brings_fingers_into_contact(tmp_path: Path) -> None:
    doc = _three_doc(
        posture={j: 0.3 for j in _three_doc()["posture"]},
        object={
            "type": "box",
            "size": [0.05, 0.05, 0.05],
            "position": [0, 0, 0.09],
            "orientation": {"rpy": [0, 0, 0.3]},
            "mass": 0.05,
        },
        ik={"tolerance": 1e-7, "collision_margin": None},  # the fingers' contact alone
        contact_tolerance=1e-6,
    )
    spec = spec_from_hand_document(doc, tmp_path)
    assert all(abs(c["gap"]) <= 1e-7 for c in spec.matrices["contacts"])
