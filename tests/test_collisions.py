"""Collision geometry of the hand: coal's signed distances against closed forms.

Closed forms used (independent of coal's GJK/EPA):
- sphere (centre c, radius r) and an axis-aligned box (half sizes h) in the box frame: with
  ``d = |max(|c| - h, 0)|`` the distance from c to the box, depth ``r - d`` when c is outside,
  and ``r + min(h - |c|)`` when c is inside;
- two spheres: depth ``r1 + r2 - |c1 - c2|``;
- a sphere and a cylinder's side (axis z, radius R): depth ``r + R - rho`` with rho the
  distance of the centre from the axis, when the centre lies within the cylinder's height.
Tolerance: 1e-9 m for primitives (coal's EPA converges to ~1e-12 here), 1e-6 m for a mesh.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from handgrasp.core.exceptions import InvalidInputError
from handgrasp.hand import load_hand, solve_contact_ik
from handgrasp.hand.collisions import HandCollisionModel, check_collisions, collision_model
from handgrasp.hand.objects import Box, Cylinder, MeshObject, Pose, Sphere, object_from_dict

ROOT = Path(__file__).resolve().parent.parent
PALM_HALF = np.array([0.06, 0.06, 0.01])  # three_finger_hand.urdf: palm box 0.12 x 0.12 x 0.02 at z = -0.01
PALM_CENTER = np.array([0.0, 0.0, -0.01])
TIP_RADIUS = 0.01
PRIMITIVE_TOL = 1e-9


def sphere_box_depth(c_box: np.ndarray, r: float, half: np.ndarray) -> float:
    """Penetration depth of a sphere (centre in the box frame) into an axis-aligned box [m]."""
    outside = np.maximum(np.abs(c_box) - half, 0.0)
    if np.any(outside > 0.0):
        return r - float(np.linalg.norm(outside))
    return r + float(np.min(half - np.abs(c_box)))


@pytest.fixture(scope="module")
def three() -> object:
    return load_hand("three_finger_hand")


def _posture(hand, **values):
    return hand.at({**{j: 0.0 for j in hand.joint_names}, **values})


def _pair(report, link, other):
    found = [p for p in report.proximities if {p.link, p.other} == {link, other}]
    assert len(found) <= 1
    return found[0] if found else None


@pytest.mark.parametrize(
    "center, radius",
    [
        ([0.0, 0.0, 0.035], 0.04),  # 5 mm into the palm's top face
        ([0.055, -0.03, 0.039], 0.04),  # 1 mm, near an edge
        ([0.07, 0.0, 0.0], 0.015),  # on the side face, 5 mm
        ([0.065, 0.065, 0.005], 0.01),  # near a corner: the distance to the corner decides
    ],
)
def test_object_sphere_against_the_palm_box(three, center, radius) -> None:
    post = _posture(three)
    obj = Sphere(radius, pose=Pose(np.array(center)))
    report = check_collisions(post, obj, self_collision=False)
    palm = _pair(report, "palm", "object")
    expected = sphere_box_depth(np.array(center) - PALM_CENTER, radius, PALM_HALF)
    assert palm is not None
    assert abs(palm.depth - expected) < PRIMITIVE_TOL
    assert palm.penetrating == (expected > 0)


def test_pairs_farther_than_the_report_distance_are_left_out(three) -> None:
    post = _posture(three)
    apart = Sphere(0.04, pose=Pose(np.array([0.0, 0.0, 0.0405])))  # 0.5 mm above the palm
    far = Sphere(0.04, pose=Pose(np.array([0.0, 0.0, 0.05])))  # 10 mm above
    near = _pair(check_collisions(post, apart, self_collision=False), "palm", "object")
    assert near is not None and abs(near.depth + 0.0005) < PRIMITIVE_TOL and not near.penetrating
    assert _pair(check_collisions(post, far, self_collision=False), "palm", "object") is None
    wide = check_collisions(post, far, self_collision=False, report_distance=0.02)
    assert abs(_pair(wide, "palm", "object").depth + 0.01) < PRIMITIVE_TOL


@pytest.mark.parametrize("overlap", [0.002, 0.0, -0.0005])
def test_fingertip_sphere_against_an_object_sphere(three, overlap) -> None:
    post = _posture(three, f0_j1=0.3, f0_j2=0.4, f0_j3=0.2)
    tip = post.fingertip_center("f0")
    direction = np.array([1.0, 2.0, 2.0]) / 3.0
    R = 0.03
    obj = Sphere(R, pose=Pose(tip + direction * (R + TIP_RADIUS - overlap)))
    as_collision = check_collisions(post, obj, self_collision=False)
    tip_pair = _pair(as_collision, "f0_tip", "object")
    assert abs(tip_pair.depth - overlap) < PRIMITIVE_TOL
    as_contact = check_collisions(post, obj, contact_fingers=["f0"], self_collision=False)
    assert _pair(as_contact, "f0_tip", "object") is None
    (contact,) = [c for c in as_contact.contacts if c.link == "f0_tip"]
    assert contact.fingertip and abs(contact.depth - overlap) < PRIMITIVE_TOL


def test_fingertip_sphere_against_a_cylinder_side(three) -> None:
    post = _posture(three, f1_j1=0.2, f1_j2=0.3)
    tip = post.fingertip_center("f1")
    R, rho = 0.02, 0.027  # centre 27 mm from the axis: 3 mm into the side
    axis_point = tip + np.array([rho, 0.0, 0.0])
    obj = Cylinder(R, 0.2, pose=Pose(axis_point))
    pair = _pair(check_collisions(post, obj, self_collision=False), "f1_tip", "object")
    assert abs(pair.depth - (TIP_RADIUS + R - rho)) < PRIMITIVE_TOL


def test_box_object_against_a_fingertip(three) -> None:
    post = _posture(three, f2_j2=0.5)
    tip = post.fingertip_center("f2")
    half = np.array([0.02, 0.03, 0.04])
    R = Pose.from_rpy([0, 0, 0], [0.3, -0.2, 0.5]).rotation
    c_box = np.array([0.0, 0.0, half[2] + TIP_RADIUS - 0.004])  # 4 mm into the top face
    obj = Box(2 * half, pose=Pose(tip - R @ c_box, R))
    pair = _pair(check_collisions(post, obj, self_collision=False), "f2_tip", "object")
    assert abs(pair.depth - sphere_box_depth(c_box, TIP_RADIUS, half)) < PRIMITIVE_TOL


def test_mesh_object_against_a_fingertip(three) -> None:
    post = _posture(three, f2_j2=0.5)
    tip = post.fingertip_center("f2")
    half = np.array([0.02, 0.03, 0.04])
    mesh = trimesh.creation.box(extents=2 * half)
    for gap in (0.003, -0.002):  # 3 mm apart, then 2 mm in
        c_box = np.array([0.0, 0.0, half[2] + TIP_RADIUS + gap])
        obj = MeshObject(mesh=mesh, pose=Pose(tip - c_box))
        pair = _pair(check_collisions(post, obj, self_collision=False, report_distance=0.01), "f2_tip", "object")
        assert abs(pair.depth + gap) < 1e-6


@pytest.mark.parametrize("fold", [(0.8, 1.2, 1.5), (1.0, 1.5, 1.5), (1.2, 1.8, 1.8)])
def test_self_collision_of_a_folded_finger(three, fold) -> None:
    """A finger curled into the palm: its tip sphere against the palm box by the closed form;
    its first link (on the palm) and consecutive links are adjacent and never reported."""
    post = _posture(three, f0_j1=fold[0], f0_j2=fold[1], f0_j3=fold[2])
    report = check_collisions(post)
    c = post.fingertip_center("f0") - PALM_CENTER
    expected = sphere_box_depth(c, TIP_RADIUS, PALM_HALF)
    pair = _pair(report, "palm", "f0_tip")
    assert expected > 0 and pair is not None
    assert abs(pair.depth - expected) < PRIMITIVE_TOL
    assert not report.collision_free
    adjacent = [("palm", "f0_link1"), ("f0_link1", "f0_link2"), ("f0_link2", "f0_link3"), ("f0_link3", "f0_tip")]
    for a, b in adjacent:
        assert _pair(report, a, b) is None


def test_an_open_hand_is_free_of_self_collision(three) -> None:
    report = check_collisions(_posture(three))
    assert report.proximities == () and report.collision_free


def test_srdf_disabled_pairs_are_not_checked(three, tmp_path) -> None:
    srdf = tmp_path / "hand.srdf"
    srdf.write_text('<robot name="h"><disable_collisions link1="palm" link2="f0_tip" reason="test"/></robot>')
    post = _posture(three, f0_j1=0.8, f0_j2=1.2, f0_j3=1.5)
    plain = HandCollisionModel(three).check(post)
    masked = HandCollisionModel(three, srdf=srdf).check(post)
    assert _pair(plain, "palm", "f0_tip") is not None
    assert _pair(masked, "palm", "f0_tip") is None
    assert _pair(masked, "palm", "f0_link3") is not None
    with pytest.raises(InvalidInputError, match="hand.srdf"):
        HandCollisionModel(three, srdf=tmp_path / "missing.srdf")


def test_the_collision_model_is_built_once_per_hand(three) -> None:
    assert collision_model(three) is collision_model(three)


def test_allegro_example_posture_penetrates_the_sphere() -> None:
    """At the contact-IK posture of examples/allegro_sphere.yaml the index and ring fingers'
    ``link_2.0``/``link_3.0`` and ``link_10.0``/``link_11.0`` boxes are inside the sphere; the
    depths are checked against the sphere-box closed form in each box's frame."""
    doc = yaml.safe_load((ROOT / "examples" / "allegro_sphere.yaml").read_text())
    hand = load_hand("allegro_right_hand")
    obj = object_from_dict(doc["object"], ROOT / "examples")
    fingers = [c["finger"] for c in doc["contacts"]]
    ik = solve_contact_ik(hand, hand.at(doc["posture"]), obj, fingers)
    assert ik.success
    report = check_collisions(ik.posture, obj, contact_fingers=fingers)
    penetrating = {p.link: p.depth for p in report.penetrations if p.other == "object"}
    assert set(penetrating) == {"link_2.0", "link_3.0", "link_10.0", "link_11.0"}
    model = collision_model(hand)
    for i, geometry in enumerate(model.geometries):
        if model.links[i] not in penetrating:
            continue
        T = ik.posture.joint_placement(geometry.parentJoint) * geometry.placement
        c_box = T.rotation.T @ (obj.pose.position - T.translation)
        half = np.asarray(geometry.geometry.halfSide)
        assert abs(penetrating[model.links[i]] - _box_in_sphere_depth(c_box, half, obj.radius)) < PRIMITIVE_TOL
    assert abs(penetrating["link_3.0"] - 4.35e-3) < 0.01e-3 and abs(penetrating["link_2.0"] - 2.30e-3) < 0.01e-3
    assert all(abs(c.depth) < 1e-3 for c in report.contacts) and len(report.contacts) == 4


def _box_in_sphere_depth(c_box: np.ndarray, half: np.ndarray, R: float) -> float:
    """Depth of a box into a sphere of radius R whose centre lies outside the box (c_box in the
    box frame): R minus the distance from the centre to the box."""
    return R - float(np.linalg.norm(np.maximum(np.abs(c_box) - half, 0.0)))


def test_the_view_marks_penetrating_links_in_red() -> None:
    from handgrasp.hand.hand_grasp import grasp_at_posture
    from handgrasp.viz import geometry as geo
    from handgrasp.viz.scene import build_scene

    doc = yaml.safe_load((ROOT / "examples" / "allegro_sphere.yaml").read_text())
    hand = load_hand("allegro_right_hand")
    obj = object_from_dict(doc["object"], ROOT / "examples")
    fingers = [c["finger"] for c in doc["contacts"]]
    ik = solve_contact_ik(hand, hand.at(doc["posture"]), obj, fingers)
    scene = build_scene(grasp_at_posture(ik.posture, obj, doc["contacts"]))
    red = {g.path for g in scene.glyphs if g.color == geo.COLLISION_COLOR and g.wireframe}
    assert red == {f"collisions/link_{i}" for i in ("2.0", "3.0", "10.0", "11.0")}
    (line,) = [s for s in scene.legend if s.startswith("Red wireframes:")]
    assert "link_3.0 in object by 4.35 mm" in line
    model = collision_model(hand)
    vertices, _ = model.link_mesh(ik.posture, "link_3.0")
    assert np.min(np.linalg.norm(vertices - obj.pose.position, axis=1)) < obj.radius  # drawn where it penetrates


def _analyze_json(path: Path) -> dict:
    import json
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "handgrasp.cli", "analyze", str(path), "--json", "--matrices"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_analyze_reports_the_old_penetrating_posture(tmp_path) -> None:
    """The example without its collision margin (``collision_margin: null``, its IK posture before): analyze
    names the four penetrating boxes with depths within 0.2 mm of 4.35 and 2.30 mm."""
    import subprocess
    import sys

    doc = yaml.safe_load((ROOT / "examples" / "allegro_sphere.yaml").read_text())
    doc["ik"] = {"collision_margin": None}
    path = tmp_path / "allegro_sphere_no_margin.yaml"
    path.write_text(yaml.safe_dump(doc))
    collisions = _analyze_json(path)["collisions"]
    depths = {c["link"]: c["depth"] for c in collisions if c["other"] == "object" and c["depth"] > 0}
    assert set(depths) == {"link_2.0", "link_3.0", "link_10.0", "link_11.0"}
    assert abs(depths["link_3.0"] - 4.35e-3) < 0.2e-3 and abs(depths["link_10.0"] - 2.30e-3) < 0.2e-3
    assert all(set(c) == {"link", "other", "depth"} for c in collisions)
    command = [sys.executable, "-m", "handgrasp.cli", "analyze", str(path)]
    table = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert "collisions    : link_3.0 in object by 4.35 mm" in table.stdout


def test_the_example_posture_keeps_every_link_out_of_the_sphere() -> None:
    """examples/allegro_sphere.yaml (collision margin 1 mm): analyze reports no pair within
    1 mm, and at the posture it reports every link box is at least 1 mm - 1e-6 m from the
    sphere by the sphere-box closed form (the issue asks for at most 0.5 mm of penetration)."""
    answer = _analyze_json(ROOT / "examples" / "allegro_sphere.yaml")
    assert all(c["depth"] <= -1e-3 + 1e-6 for c in answer["collisions"])
    hand = load_hand("allegro_right_hand")
    posture = hand.at(answer["posture"])
    doc = yaml.safe_load((ROOT / "examples" / "allegro_sphere.yaml").read_text())
    obj = object_from_dict(doc["object"], ROOT / "examples")
    model = collision_model(hand)
    checked = 0
    for i, geometry in enumerate(model.geometries):
        if hasattr(geometry.geometry, "halfSide"):
            T = posture.joint_placement(geometry.parentJoint) * geometry.placement
            c_box = T.rotation.T @ (obj.pose.position - T.translation)
            depth = _box_in_sphere_depth(c_box, np.asarray(geometry.geometry.halfSide), obj.radius)
            assert depth <= -1e-3 + 1e-6, model.links[i]
            checked += 1
    assert checked == 17  # the palm and every finger link: boxes in the Allegro URDF


def test_plain_grasp_files_have_no_collision_report() -> None:
    from handgrasp.core.analyze import analyze
    from handgrasp.files.grasp_file import load_grasp_file

    spec = load_grasp_file(ROOT / "examples" / "grasps" / "two_finger_sfce.json")
    assert spec.collisions is None and "collisions" not in analyze(spec).to_json()


def test_contact_ik_keeps_the_other_links_out_of_the_object() -> None:
    """With a 1 mm collision margin the Allegro example's IK ends with every fingertip on the
    sphere (gaps <= 1e-6 m) and every other link box at least 1 mm from it, checked with the
    sphere-box closed form in each box's frame; without it, the boxes penetrate (above)."""
    doc = yaml.safe_load((ROOT / "examples" / "allegro_sphere.yaml").read_text())
    hand = load_hand("allegro_right_hand")
    obj = object_from_dict(doc["object"], ROOT / "examples")
    fingers = [c["finger"] for c in doc["contacts"]]
    ik = solve_contact_ik(hand, hand.at(doc["posture"]), obj, fingers, collision_margin=1e-3)
    assert ik.success and ik.blocking == {} and max(abs(g) for g in ik.gaps.values()) <= 1e-6
    model = collision_model(hand)
    tips = {hand.fingertip(f).frame for f in fingers}
    for i, geometry in enumerate(model.geometries):
        if model.links[i] in tips:
            continue
        T = ik.posture.joint_placement(geometry.parentJoint) * geometry.placement
        c_box = T.rotation.T @ (obj.pose.position - T.translation)
        if hasattr(geometry.geometry, "halfSide"):
            clearance = -_box_in_sphere_depth(c_box, np.asarray(geometry.geometry.halfSide), obj.radius)
            assert clearance >= 1e-3 - 1e-6, model.links[i]
    assert check_collisions(ik.posture, obj, contact_fingers=fingers).penetrations == ()


def test_contact_ik_names_the_link_in_the_way(three) -> None:
    """The three-finger hand reaching for a sphere above its palm: with its joints at their
    limits, finger f0 cannot touch without its last link coming within the margin; the local
    IK (no restarts) says so and names the link, instead of a silent penetrating posture."""
    obj = Sphere(0.035, pose=Pose(np.array([0.005, 0.002, 0.10])))
    rough = {j: 0.3 for j in three.joint_names}
    free = solve_contact_ik(three, rough, obj)
    assert free.success
    inside = check_collisions(free.posture, obj, contact_fingers=three.fingers).penetrations
    assert any(p.link == "f0_link3" for p in inside)
    kept = solve_contact_ik(three, rough, obj, collision_margin=1e-3, restarts=0)
    assert not kept.success and "f0" in kept.unreached and "f0_link3" in kept.blocking and kept.restarts == 0
    assert "f0_link3" in kept.message() and "1 mm margin" in kept.message()
    report = check_collisions(kept.posture, obj, contact_fingers=three.fingers)
    assert all(p.depth <= -1e-3 + 1e-6 for p in report.proximities if p.other == "object")


def _assert_kept_off(result, obj, margin=1e-3) -> None:
    assert result.success, result.message()
    assert all(abs(g) <= result.tolerance for g in result.gaps.values())
    report = check_collisions(
        result.posture, obj, contact_fingers=result.fingers, report_distance=0.01, self_collision=False
    )
    assert report.proximities and all(p.depth <= -margin + 1e-6 for p in report.proximities if not p.fingertip)


@pytest.mark.parametrize("height", [0.09, 0.10])
def test_contact_ik_restarts_the_blocked_fingers(three, height) -> None:
    """The case above (and the issue's, 1 cm lower): the local IK leaves every finger at its
    limits, short of the sphere; re-seeding only the failing fingers' joints (from a coarse
    grid over them) finds postures with the tips on the sphere and every link >= 1 mm off."""
    obj = Sphere(0.035, pose=Pose(np.array([0.005, 0.002, height])))
    rough = {j: 0.3 for j in three.joint_names}
    local = solve_contact_ik(three, rough, obj, collision_margin=1e-3, restarts=0)
    assert not local.success
    kept = solve_contact_ik(three, rough, obj, collision_margin=1e-3)
    _assert_kept_off(kept, obj)
    assert 1 <= kept.restarts <= 3 * 8
    again = solve_contact_ik(three, rough, obj, collision_margin=1e-3)  # deterministic
    assert np.array_equal(again.posture.values, kept.posture.values) and again.restarts == kept.restarts
    assert again.iterations == kept.iterations


def test_contact_ik_restarts_leave_reached_fingers_alone(three) -> None:
    """Only the failing fingers are re-seeded: at 10 cm the local IK leaves f0 short (its last
    link at the margin) while f1 and f2 touch with their links kept off; the restarts change
    f0's joints only. Without a margin nothing restarts."""
    obj = Sphere(0.035, pose=Pose(np.array([0.005, 0.002, 0.10])))
    rough = {j: 0.3 for j in three.joint_names}
    local = solve_contact_ik(three, rough, obj, collision_margin=1e-3, restarts=0)
    assert local.unreached == ("f0",) and local.restarts == 0
    kept = solve_contact_ik(three, rough, obj, collision_margin=1e-3)
    _assert_kept_off(kept, obj)
    others = [three.joint_index(j) for f in ("f1", "f2") for j in three.finger_joints(f)]
    assert np.array_equal(kept.posture.values[others], local.posture.values[others])
    assert solve_contact_ik(three, rough, obj).restarts == 0
    with pytest.raises(InvalidInputError, match="ik.restarts"):
        solve_contact_ik(three, rough, obj, collision_margin=1e-3, restarts=-1)


def test_hand_documents_take_the_collision_margin(tmp_path) -> None:
    from handgrasp.files.hand_document import spec_from_hand_document

    doc = yaml.safe_load((ROOT / "examples" / "allegro_sphere.yaml").read_text())
    doc["ik"] = {"collision_margin": 0.001}
    spec = spec_from_hand_document(doc, ROOT / "examples")
    assert spec.collisions is not None and all(c["depth"] <= -1e-3 + 1e-6 for c in spec.collisions)
    doc["ik"] = {"collision_margin": -1}
    with pytest.raises(InvalidInputError, match="ik.collision_margin"):
        spec_from_hand_document(doc, ROOT / "examples")
