"""The hand (URDF, Pinocchio, postures), objects and their contact geometry, contact IK."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from handgrasp.core.exceptions import InvalidInputError
from handgrasp.hand.contact_ik import solve_contact_ik
from handgrasp.hand.model import KNOWN_HANDS, Hand, example_robot_data_dir, load_hand
from handgrasp.hand.objects import (
    Box,
    Cylinder,
    MeshObject,
    Pose,
    Sphere,
    object_from_dict,
    rotation_from_quaternion,
    rotation_from_rpy,
    sphere_contact,
)

REPO = Path(__file__).resolve().parent.parent
THREE_FINGER_URDF = REPO / "handgrasp" / "hand" / "urdf" / "three_finger_hand.urdf"

#: The Allegro sphere grasp used by examples/allegro_sphere.yaml: a sphere of radius 0.04 m
#: at (0.08, 0, 0.06) m in palm_link, reached by contact IK from this rough posture.
ALLEGRO_SPHERE = {"radius": 0.04, "position": [0.08, 0.0, 0.06]}
ALLEGRO_ROUGH = {
    **{f"joint_{k}.0": 0.0 for k in (0, 4, 8)},
    **{f"joint_{k}.0": 0.6 for k in (1, 2, 3, 5, 6, 7, 9, 10, 11)},
    "joint_12.0": 1.0,
    "joint_13.0": 0.6,
    "joint_14.0": 0.5,
    "joint_15.0": 0.5,
}


@pytest.fixture(scope="module")
def three() -> Hand:
    return load_hand("three_finger_hand")


@pytest.fixture(scope="module")
def allegro_right() -> Hand:
    return load_hand("allegro_right_hand")


@pytest.fixture(scope="module")
def allegro_left() -> Hand:
    return load_hand("allegro_left_hand")


# ---------------------------------------------------------------------------------------------
# The test hand, worked by hand


def test_three_finger_hand_geometry_by_hand(three: Hand) -> None:
    assert three.joint_names == tuple(f"f{k}_j{j}" for k in range(3) for j in (1, 2, 3))
    np.testing.assert_allclose(three.effort_limits, [1.0, 0.6, 0.3] * 3)
    np.testing.assert_allclose(three.lower_limits, [-0.3, -0.2, -0.2] * 3)
    np.testing.assert_allclose(three.upper_limits, [1.5, 1.8, 1.8] * 3)
    assert {f: t.radius for f, t in three.fingertips.items()} == {"f0": 0.01, "f1": 0.01, "f2": 0.01}
    straight = three.at(np.zeros(9))
    for k, f in enumerate(three.fingers):
        th = 2 * np.pi * k / 3
        np.testing.assert_allclose(
            straight.fingertip_center(f), [0.04 * np.cos(th), 0.04 * np.sin(th), 0.12], atol=1e-12
        )
    # finger f0 (in the x-z plane) curled: a planar 3R arm with links 0.05, 0.04, 0.03,
    # curling towards -x: tip at (0.04 - sum l_i sin(phi_i), 0, sum l_i cos(phi_i))
    q = np.zeros(9)
    q[:3] = [0.3, 0.4, 0.5]
    phi = np.cumsum(q[:3])
    expected = [0.04 - np.dot([0.05, 0.04, 0.03], np.sin(phi)), 0.0, np.dot([0.05, 0.04, 0.03], np.cos(phi))]
    np.testing.assert_allclose(three.at(q).fingertip_center("f0"), expected, atol=1e-12)
    # straight fingers: every link's centre of mass is above its joint axis -> g(q) = 0
    np.testing.assert_allclose(straight.gravity_torques(), 0.0, atol=1e-12)
    # f0 fully bent horizontal at j1 = pi/2 is outside the limits; at j1 = 1.5, check g_1:
    q = np.zeros(9)
    q[0] = 1.5
    g = three.at(q).gravity_torques([0, 0, -9.81])
    # torque about f0_j1 of the finger's weight: sum m_i * 9.81 * x-lever (x along -x dir)
    masses, coms = [0.04, 0.03, 0.02, 0.005], [0.025, 0.07, 0.105, 0.12]
    expected_g1 = -sum(m * 9.81 * c * np.sin(1.5) for m, c in zip(masses, coms))
    assert g[0] == pytest.approx(expected_g1, rel=1e-12)


def test_fingertip_radius_read_from_urdf(allegro_right: Hand) -> None:
    assert set(allegro_right.fingertips) == {"index", "middle", "ring", "thumb"}
    assert [t.frame for t in allegro_right.fingertips.values()] == [
        "link_3.0_tip",
        "link_7.0_tip",
        "link_11.0_tip",
        "link_15.0_tip",
    ]
    assert all(t.radius == 0.012 for t in allegro_right.fingertips.values())
    np.testing.assert_array_equal(allegro_right.effort_limits, 15.0)


def test_fingertips_detected_when_not_given() -> None:
    hand = Hand(THREE_FINGER_URDF)
    assert {f: t.frame for f, t in hand.fingertips.items()} == {
        "f0_tip": "f0_tip",
        "f1_tip": "f1_tip",
        "f2_tip": "f2_tip",
    }


def test_known_hands_and_example_robot_data() -> None:
    assert {"allegro_right_hand", "allegro_left_hand"} <= set(KNOWN_HANDS)
    share = example_robot_data_dir()
    assert (share / "robots/allegro_hand_description/urdf/allegro_right_hand.urdf").is_file()
    with pytest.raises(InvalidInputError, match="allegro_right_hand"):
        load_hand("shadow_hand")


def test_effort_and_position_limits_overridable(three: Hand) -> None:
    hand = Hand(THREE_FINGER_URDF, effort_limits={"f1_j2": 0.25}, position_limits={"f0_j1": (0.0, 1.0)})
    assert hand.effort_limits[hand.joint_index("f1_j2")] == 0.25
    assert hand.effort_limits[hand.joint_index("f1_j1")] == 1.0
    assert (hand.lower_limits[0], hand.upper_limits[0]) == (0.0, 1.0)
    other = three.with_limits(effort_limits=2.0)
    np.testing.assert_array_equal(other.effort_limits, 2.0)
    np.testing.assert_allclose(three.effort_limits, [1.0, 0.6, 0.3] * 3)  # unchanged
    with pytest.raises(InvalidInputError, match="effort_limits.bogus"):
        three.with_limits(effort_limits={"bogus": 1.0})


# ---------------------------------------------------------------------------------------------
# Postures by name, never by position silently


def test_allegro_joint_names_matched_by_name(allegro_right: Hand, allegro_left: Hand) -> None:
    for hand in (allegro_right, allegro_left):
        urdf_order = list(hand.urdf.actuated_joint_names)
        assert sorted(urdf_order) == sorted(hand.joint_names)
        assert urdf_order != list(hand.joint_names)  # Pinocchio reorders Allegro's joints
        rng = np.random.default_rng(3)
        values = {
            j: float(rng.uniform(lo, hi)) for j, lo, hi in zip(hand.joint_names, hand.lower_limits, hand.upper_limits)
        }
        in_urdf_order = {j: values[j] for j in urdf_order}
        posture = hand.at(in_urdf_order)
        for j, v in values.items():
            joint = hand.model.joints[hand.model.getJointId(j)]
            assert posture.q[joint.idx_q] == v
        assert posture.as_dict() == values
        # a vector is read in model order and must have one value per joint
        assert hand.at(posture.values).as_dict() == values


def test_left_and_right_allegro_are_mirror_images(allegro_right: Hand, allegro_left: Hand) -> None:
    right = allegro_right.at(ALLEGRO_ROUGH)
    left = allegro_left.at(ALLEGRO_ROUGH)
    mirror = np.diag([1.0, -1.0, 1.0])
    for f in ("index", "middle", "ring", "thumb"):
        np.testing.assert_allclose(left.fingertip_center(f), mirror @ right.fingertip_center(f), atol=1e-6)


def test_posture_is_frozen_and_read_only(three: Hand) -> None:
    values = np.full(9, 0.2)
    posture = three.at(values)
    values[0] = 1.0  # the caller's array is copied
    assert posture.values[0] == 0.2
    with pytest.raises(ValueError):
        posture.q[0] = 0.5
    with pytest.raises(ValueError):
        posture.values[0] = 0.5
    with pytest.raises(dataclasses.FrozenInstanceError):
        posture.q = np.zeros(9)  # type: ignore[misc]
    # kinematics up to date: the placements are those of a fresh Pinocchio computation
    model = pin.buildModelFromUrdf(str(THREE_FINGER_URDF))
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.full(9, 0.2))
    fid = model.getFrameId("f2_tip")
    np.testing.assert_allclose(posture.placement("f2_tip").homogeneous, data.oMf[fid].homogeneous, atol=1e-14)


def test_bad_postures(three: Hand) -> None:
    with pytest.raises(InvalidInputError, match="one value per joint in model order") as err:
        three.at(np.zeros(8))
    assert err.value.field == "posture"
    with pytest.raises(InvalidInputError) as err:
        three.at({**{j: 0.0 for j in three.joint_names}, "f3_j1": 0.1})
    assert err.value.field == "posture.f3_j1" and "f0_j1" in str(err.value)
    with pytest.raises(InvalidInputError, match="missing joints: f2_j3"):
        three.at({j: 0.0 for j in three.joint_names[:-1]})
    with pytest.raises(InvalidInputError) as err:
        three.at({**{j: 0.0 for j in three.joint_names}, "f1_j2": 2.5})
    assert err.value.field == "posture.f1_j2" and "[-0.2, 1.8]" in str(err.value)
    three.at({**{j: 0.0 for j in three.joint_names}, "f1_j2": 2.5}, check_limits=False)  # explicit opt-out
    with pytest.raises(InvalidInputError) as err:
        three.at({**{j: 0.0 for j in three.joint_names}, "f1_j2": "a lot"})
    assert err.value.field == "posture.f1_j2"


def test_bad_urdf_and_fingertips(tmp_path: Path) -> None:
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(InvalidInputError, match="not valid XML") as err:
        Hand(broken)
    assert err.value.field == "hand.urdf"
    incomplete = tmp_path / "incomplete.urdf"
    incomplete.write_text(
        "<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
        "<parent link='a'/><child link='b'/></joint></robot>"
    )
    with pytest.raises(InvalidInputError, match="limit"):
        Hand(incomplete)
    with pytest.raises(InvalidInputError, match="not found"):
        Hand(tmp_path / "missing.urdf")
    with pytest.raises(InvalidInputError) as err:
        Hand(THREE_FINGER_URDF, fingertips={"a": {"frame": "f9_tip", "radius": 0.01}})
    assert err.value.field == "hand.fingertips.a.frame"
    assert "f0_tip" in str(err.value) and "f2_link3" in str(err.value)  # lists the frames that exist
    with pytest.raises(InvalidInputError, match="give the radius"):
        Hand(THREE_FINGER_URDF, fingertips={"a": "f0_link3"})


def test_finger_joints(three: Hand, allegro_right: Hand) -> None:
    assert three.finger_joints("f1") == ("f1_j1", "f1_j2", "f1_j3")
    assert allegro_right.finger_joints("thumb") == ("joint_12.0", "joint_13.0", "joint_14.0", "joint_15.0")
    assert three.fingertip("f2_tip").finger == "f2"  # a tip frame's name also names its finger
    with pytest.raises(InvalidInputError, match="f0, f1, f2"):
        three.fingertip("thumb")


def test_trimesh_scene(three: Hand) -> None:
    scene = three.trimesh_scene({j: 0.0 for j in three.joint_names})
    np.testing.assert_allclose(scene.bounds[1][2], 0.13, atol=1e-9)  # tip sphere top at q = 0


# ---------------------------------------------------------------------------------------------
# Objects and contact geometry


def test_rotations() -> None:
    R = rotation_from_rpy([0.1, -0.4, 0.7])
    Rz, Ry, Rx = (pin.utils.rotate(a, t) for a, t in (("z", 0.7), ("y", -0.4), ("x", 0.1)))
    np.testing.assert_allclose(R, Rz @ Ry @ Rx, atol=1e-15)
    quat = pin.Quaternion(R)  # Pinocchio's coeffs() are (x, y, z, w)
    np.testing.assert_allclose(rotation_from_quaternion(quat.coeffs()), R, atol=1e-14)


def test_sphere_box_cylinder_closest_points() -> None:
    pose = Pose.from_rpy([0.1, 0.2, 0.3], [0.3, -0.2, 0.5])
    s = Sphere(0.05, pose=pose)
    point = pose.transform_point([0.0, 0.08, 0.0])
    q = s.closest_surface(point)
    assert q.distance == pytest.approx(0.03)
    np.testing.assert_allclose(q.normal, pose.rotation[:, 1], atol=1e-14)
    np.testing.assert_allclose(q.point, pose.transform_point([0, 0.05, 0]), atol=1e-14)

    b = Box([0.1, 0.2, 0.3], pose=pose)
    cases = {  # local point: (distance, closest local point, outward normal)
        (0.08, 0.0, 0.0): (0.03, (0.05, 0, 0), (1, 0, 0)),
        (0.0, 0.0, -0.14): (-0.01, (0, 0, -0.15), (0, 0, -1)),
        (0.08, 0.14, 0.0): (0.05, (0.05, 0.1, 0), (0.6, 0.8, 0)),
    }
    for p, (d, cp, n) in cases.items():
        q = b.closest_surface(pose.transform_point(p))
        assert q.distance == pytest.approx(d)
        np.testing.assert_allclose(q.point, pose.transform_point(cp), atol=1e-14)
        np.testing.assert_allclose(q.normal, pose.rotation @ np.array(n), atol=1e-14)

    c = Cylinder(0.03, 0.1, pose=pose)
    cases = {
        (0.0, 0.05, 0.01): (0.02, (0, 0.03, 0.01), (0, 1, 0)),
        (0.01, 0.0, 0.07): (0.02, (0.01, 0, 0.05), (0, 0, 1)),
        (0.0, 0.0, 0.045): (-0.005, (0, 0, 0.05), (0, 0, 1)),
        (0.0, -0.06, -0.09): (0.05, (0, -0.03, -0.05), (0, -0.6, -0.8)),
    }
    for p, (d, cp, n) in cases.items():
        q = c.closest_surface(pose.transform_point(p))
        assert q.distance == pytest.approx(d)
        np.testing.assert_allclose(q.point, pose.transform_point(cp), atol=1e-14)
        np.testing.assert_allclose(q.normal, pose.rotation @ np.array(n), atol=1e-14)


def test_mesh_object_matches_box() -> None:
    pose = Pose.from_quaternion([0.1, 0.0, 0.2], [0.1, 0.2, 0.3, 0.9])
    box = Box([0.1, 0.08, 0.06], pose=pose)
    mesh = MeshObject(mesh=Box([0.1, 0.08, 0.06])._local_trimesh(), pose=pose)
    rng = np.random.default_rng(0)
    for _ in range(10):
        p = pose.transform_point(rng.uniform(-0.1, 0.1, 3))
        a, b = box.closest_surface(p), mesh.closest_surface(p)
        assert a.distance == pytest.approx(b.distance, abs=1e-9)
        np.testing.assert_allclose(a.point, b.point, atol=1e-9)


def test_sphere_contact_and_weight() -> None:
    obj = Sphere(0.05, pose=Pose([0.0, 0.0, 0.1]), mass=0.2, center_of_mass=[0.01, 0.0, 0.0])
    c = sphere_contact(obj, [0.0, 0.07, 0.1], 0.01)
    assert c.gap == pytest.approx(0.01)
    np.testing.assert_allclose(c.normal, [0, -1, 0])  # the finger pushes towards the centre
    np.testing.assert_allclose(c.point, [0, 0.05, 0.1])
    F = obj.holding_wrench([0, 0, -9.81])
    np.testing.assert_allclose(F[:3], [0, 0, 0.2 * 9.81])
    np.testing.assert_allclose(F[3:], -np.cross([0.01, 0, 0], [0, 0, -0.2 * 9.81]))


def test_object_from_dict() -> None:
    obj = object_from_dict(
        {
            "type": "box",
            "size": [0.1, 0.1, 0.2],
            "position": [0, 0, 0.1],
            "orientation": {"rpy": [0, 0, 0.5]},
            "mass": 0.3,
        }
    )
    assert isinstance(obj, Box) and obj.mass == 0.3
    np.testing.assert_allclose(obj.pose.rotation, rotation_from_rpy([0, 0, 0.5]))
    obj = object_from_dict({"type": "cylinder", "radius": 0.02, "height": 0.1, "orientation": [0, 0, 0, 1]})
    assert isinstance(obj, Cylinder)
    for doc, field in [
        ({"type": "cone"}, "object.type"),
        ({"type": "sphere"}, "object.radius"),
        ({"type": "sphere", "radius": -1}, "object.radius"),
        ({"type": "sphere", "radius": 0.1, "colour": "red"}, "object.colour"),
        ({"type": "sphere", "radius": 0.1, "orientation": [1, 2]}, "object.orientation"),
        ({"type": "box", "size": [0.1, 0.1]}, "object.size"),
        ({"type": "sphere", "radius": 0.1, "mass": -2}, "object.mass"),
    ]:
        with pytest.raises(InvalidInputError) as err:
            object_from_dict(doc)
        assert err.value.field == field, (doc, err.value)


# ---------------------------------------------------------------------------------------------
# Contact IK


def test_contact_ik_three_finger_hand(three: Hand) -> None:
    obj = Sphere(0.035, pose=Pose([0.005, 0.002, 0.10]))
    rough = {j: 0.3 for j in three.joint_names}
    result = solve_contact_ik(three, rough, obj)
    assert result.success and result.unreached == ()
    for f in three.fingers:
        gap = sphere_contact(obj, result.posture.fingertip_center(f), 0.01).gap
        assert abs(gap) < 1e-6 and gap == pytest.approx(result.gaps[f], abs=1e-15)
    v = result.posture.values
    assert np.all(v >= three.lower_limits) and np.all(v <= three.upper_limits)


def test_contact_ik_moves_only_chosen_fingers_and_reports_unreached(three: Hand) -> None:
    obj = Sphere(0.035, pose=Pose([0.005, 0.002, 0.10]))
    rough = {j: 0.3 for j in three.joint_names}
    only = solve_contact_ik(three, rough, obj, ["f1"])
    assert only.success and only.fingers == ("f1",)
    moved = np.flatnonzero(np.abs(only.posture.values - 0.3) > 0)
    assert set(moved) <= {three.joint_index(j) for j in three.finger_joints("f1")}
    # f0 frozen by its limits: it cannot reach, the others still do
    stiff = three.with_limits(position_limits={j: (0.3, 0.3) for j in three.finger_joints("f0")})
    result = solve_contact_ik(stiff, rough, obj)
    assert result.unreached == ("f0",) and set(result.reached) == {"f1", "f2"}
    assert abs(result.gaps["f0"]) > 1e-3 and "f0 (gap" in result.message()  # penetrates, stuck
    far = Sphere(0.02, pose=Pose([0.0, 0.0, 0.5]))
    assert set(solve_contact_ik(three, rough, far).unreached) == {"f0", "f1", "f2"}


@pytest.mark.parametrize("name", ["allegro_right_hand", "allegro_left_hand"])
def test_contact_ik_allegro_sphere(name: str) -> None:
    hand = load_hand(name)
    obj = Sphere(ALLEGRO_SPHERE["radius"], pose=Pose(ALLEGRO_SPHERE["position"]))
    result = solve_contact_ik(hand, ALLEGRO_ROUGH, obj)
    assert result.success, result.message()
    assert len(result.reached) == 4
    for f in hand.fingers:
        tip = hand.fingertip(f)
        gap = obj.signed_distance(result.posture.fingertip_center(f)) - tip.radius
        assert abs(gap) < 1e-4
    v = result.posture.values
    assert np.all(v >= hand.lower_limits) and np.all(v <= hand.upper_limits)


def test_the_urdf_outline_reads_what_yourdfpy_reads(three: Hand, allegro_right: Hand) -> None:
    """The light reader of the fingertip spheres (no yourdfpy at start-up) against yourdfpy's
    parse of the same files: every link's first sphere collision and the joints' parent links."""
    for hand in (three, allegro_right):
        urdf = hand.urdf  # yourdfpy, read on first use
        assert hand.outline.links == tuple(link.name for link in urdf.robot.links)
        assert hand.outline.parents == {j.parent for j in urdf.robot.joints}
        for link in urdf.robot.links:
            spheres = [c for c in link.collisions if c.geometry is not None and c.geometry.sphere is not None]
            found = hand.outline.sphere(link.name)
            if not spheres:
                assert found is None
                continue
            origin = np.eye(4) if spheres[0].origin is None else np.asarray(spheres[0].origin)
            assert found is not None and found[0] == spheres[0].geometry.sphere.radius
            np.testing.assert_array_equal(found[1], origin[:3, 3])
