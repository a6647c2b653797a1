"""Physics (handgrasp.sim): the MuJoCo scene's kinematics against handgrasp's (independent
kinematics: MuJoCo's URDF compiler and Pinocchio), and what happens to the examples' objects
under the joint torques of their contact forces: held with the optimal forces, dropped with ten
times the mass, lost under a disturbance once the friction is below the least with closure.

Short simulations (0.5 to 1 s of 0.5 ms steps); skipped without MuJoCo (the ``sim`` extra).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from handgrasp.core.analyze import analyze  # noqa: E402
from handgrasp.core.exceptions import InvalidInputError, SimulationError  # noqa: E402
from handgrasp.core.solve import check_force_closure  # noqa: E402
from handgrasp.files.grasp_file import read_document  # noqa: E402
from handgrasp.files.hand_document import hand_grasp_from_document  # noqa: E402
from handgrasp.sim.commands import torque_command  # noqa: E402
from handgrasp.sim.disturbance import unresisted_disturbances  # noqa: E402
from handgrasp.sim.scene import SceneOptions, build_scene  # noqa: E402
from handgrasp.sim.simulate import simulate, simulate_grasp  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
ALLEGRO = EXAMPLES / "allegro_sphere.yaml"
THREE = EXAMPLES / "three_finger_sphere.yaml"


def _document(path: Path, **changes) -> dict:
    return {**read_document(path), **changes}


@pytest.fixture(scope="module")
def grasps():
    """The two examples' hand grasps (contact IK once), their optimal forces, and documents
    at the IK's posture (no IK: variants of them keep the contacts)."""
    out = {}
    for path in (ALLEGRO, THREE):
        grasp = hand_grasp_from_document(read_document(path), EXAMPLES)
        x = analyze(grasp.to_spec(), "native").optimization.force
        fixed = _document(path, posture=grasp.posture.as_dict(), ik=False)
        out[path.stem] = (grasp, x, fixed)
    return out


def _variant(doc: dict, mass_factor: float = 1.0, mu: float | None = None):
    obj = dict(doc["object"], mass=doc["object"]["mass"] * mass_factor)
    contacts = [dict(c, mu=mu) if mu is not None else c for c in doc["contacts"]]
    return hand_grasp_from_document({**doc, "object": obj, "contacts": contacts}, EXAMPLES)


# ---------------------------------------------------------------------------------------------
# The scene's kinematics are handgrasp's


@pytest.mark.parametrize("name", ["allegro_sphere", "three_finger_sphere"])
def test_scene_jacobians_and_gravity_torques_equal_handgrasps(grasps, name):
    grasp, _, _ = grasps[name]
    scene = build_scene(grasp)
    model = scene.model
    hand = grasp.posture.hand
    rng = np.random.default_rng(7)
    postures = [grasp.posture.values]  # the grasp's, and two random ones within the limits
    lo, hi = np.maximum(hand.lower_limits, -3.0), np.minimum(hand.upper_limits, 3.0)
    postures += [rng.uniform(lo, hi) for _ in range(2)]
    for values in postures:
        posture = hand.at(values)
        data = mujoco.MjData(model)
        data.qpos[scene.joint_qpos] = values
        mujoco.mj_forward(model, data)
        # g(q): MuJoCo's bias force at rest, Pinocchio's generalized gravity
        g = posture.gravity_torques(grasp.gravity)
        assert np.abs(data.qfrc_bias[scene.joint_dof] - g).max() <= 1e-12 * max(1.0, np.abs(g).max())
        for lc in grasp.located:  # each fingertip link's Jacobian at a point on it
            body = model.geom_bodyid[scene.tip_geoms[lc.finger]]
            point = posture.fingertip_center(lc.finger) + np.array([0.003, -0.002, 0.004])
            jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
            mujoco.mj_jac(model, data, jp, jr, point, body)
            J = posture.point_jacobian(lc.frame, point)
            assert np.abs(jp[:, scene.joint_dof] - J[:3]).max() <= 1e-12
            assert np.abs(jr[:, scene.joint_dof] - J[3:]).max() <= 1e-12
        # the fingertip spheres sit where handgrasp has them
        for finger, geom in scene.tip_geoms.items():
            assert np.allclose(data.geom_xpos[geom], posture.fingertip_center(finger), atol=1e-12)


def test_the_contact_rows_of_the_scene_are_the_grasp_jacobian(grasps):
    """MuJoCo's Jacobians at the grasp's contact points, in its contact frames, are ``J``."""
    grasp, _, _ = grasps["allegro_sphere"]
    scene = build_scene(grasp)
    model, data = scene.model, scene.initial_state()
    rows = []
    for lc, c in zip(grasp.located, grasp.grasp.contacts):
        jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jac(model, data, jp, jr, lc.point, model.geom_bodyid[scene.tip_geoms[lc.finger]])
        rows.append(c.frame.T @ jp[:, scene.joint_dof])
        if c.is_soft:
            rows.append(c.normal @ jr[:, scene.joint_dof])
    assert np.abs(np.vstack(rows) - grasp.jacobian).max() <= 1e-12


# ---------------------------------------------------------------------------------------------
# The object under the torques of its forces


def test_three_finger_example_holds_under_its_optimal_torques(grasps):
    grasp, x, _ = grasps["three_finger_sphere"]
    result = simulate_grasp(grasp, x, 0.5)
    assert result.holds and result.outcome == "held"
    assert result.max_drift < 1e-4  # [m]: 0.1 mm
    assert not result.unmodeled and all(c.touching for c in result.contacts)
    # MuJoCo's contact forces at rest are the commanded ones (J^T x = tau - g, J square and regular)
    simulated = np.concatenate([c.simulated for c in result.contacts])
    assert np.abs(simulated - x).max() <= 0.01 * np.abs(x).max()
    # and they hold the object: G x_mujoco is the task wrench (the object at rest)
    assert np.abs(grasp.grasp.G @ simulated - grasp.wrench).max() <= 0.01 * np.abs(grasp.wrench[:3]).max()


def test_allegro_example_holds_with_stiffness_or_damping_not_under_light_damping(grasps):
    """Under pure torque control and light damping (0.05 N m s/rad) the motion about the Allegro
    grasp's equilibrium grows (the drift ever faster); a stiffness of 1 N m/rad about the
    posture, or damping 1 N m s/rad alone, holds it, MuJoCo's forces then those of handgrasp."""
    grasp, x, _ = grasps["allegro_sphere"]
    for options in (SceneOptions(stiffness=1.0), SceneOptions(damping=1.0)):
        held = simulate_grasp(grasp, x, 1.0, options=options)
        assert held.holds and held.max_drift < 2e-4
        simulated = np.concatenate([c.simulated for c in held.contacts])
        assert np.abs(simulated - x).max() <= 0.03 * np.abs(x).max()
    free = simulate_grasp(grasp, x, 1.0)
    assert not free.holds and free.growth == "accelerating"


@pytest.mark.parametrize(("name", "stiffness"), [("three_finger_sphere", 0.0), ("allegro_sphere", 1.0)])
def test_ten_times_the_mass_with_the_same_torques_falls(grasps, name, stiffness):
    grasp, x, doc = grasps[name]
    heavy = _variant(doc, mass_factor=10.0)
    same = torque_command(grasp, x)
    result = simulate(build_scene(heavy, SceneOptions(stiffness=stiffness)), same, 1.0)
    assert not result.holds and result.max_drift > 0.01  # [m]
    control = simulate(build_scene(grasp, SceneOptions(stiffness=stiffness)), same, 1.0)
    assert control.holds


def _least_friction_with_closure(doc: dict, lo: float = 0.01, hi: float = 2.0, rounds: int = 16) -> float:
    for _ in range(rounds):
        mid = 0.5 * (lo + hi)
        if check_force_closure(_variant(doc, mu=mid).grasp, "native").has_force_closure:
            hi = mid
        else:
            lo = mid
    return hi


def test_friction_below_the_least_with_closure_loses_the_object_under_a_disturbance(grasps):
    """At half the least friction with closure, a moment of 0.3 x weight x radius is one the
    cones cannot resist: the object is lost; at the document's friction (above the least) the
    same disturbance is held."""
    _, _, doc = grasps["three_finger_sphere"]
    mu_doc = doc["contacts"][0]["mu"]
    mu_min = _least_friction_with_closure(doc)
    assert 0.2 < mu_min < mu_doc
    low = _variant(doc, mu=0.5 * mu_min)
    assert not check_force_closure(low.grasp, "native").has_force_closure
    weight = low.object.mass * 9.81
    pushes = unresisted_disturbances(low, 0.3 * weight, 0.3 * weight * low.object.radius)
    assert pushes  # the cones alone say some push is not resisted
    x_low = analyze(low.to_spec(), "native").optimization.force  # the weight alone is held
    lost = simulate_grasp(low, x_low, 1.0, options=SceneOptions(stiffness=1.0), disturbance=pushes[0])
    assert not lost.holds and lost.max_drift > 0.01
    good = _variant(doc)
    assert not unresisted_disturbances(good, 0.3 * weight, 0.3 * weight * good.object.radius)
    x_good = analyze(good.to_spec(), "native").optimization.force
    held = simulate_grasp(good, x_good, 1.0, options=SceneOptions(stiffness=1.0), disturbance=pushes[0])
    assert held.holds


def test_links_touch_the_object_only_once_it_falls(grasps):
    """With the other links' collision boxes in the scene, the held Allegro grasp has no
    unmodeled contact (the contact IK kept them 1 mm off); ten times the mass drops the sphere
    onto them, and they are reported."""
    grasp, x, doc = grasps["allegro_sphere"]
    options = SceneOptions(damping=1.0, links=True)
    held = simulate_grasp(grasp, x, 0.5, options=options)
    assert held.holds and not held.unmodeled
    heavy = _variant(doc, mass_factor=10.0)
    fallen = simulate(build_scene(heavy, options), torque_command(grasp, x), 1.0)
    assert not fallen.holds and fallen.unmodeled
    links = {u.body for u in fallen.unmodeled}
    assert links <= set(heavy.posture.hand.model.names) | {f.name for f in heavy.posture.hand.model.frames}
    assert all(u.max_normal_force > 0 for u in fallen.unmodeled)


def test_scene_options_damping_and_their_checks(grasps):
    grasp, _, _ = grasps["allegro_sphere"]
    hand = grasp.posture.hand
    urdf = {j.name: j.dynamics.damping for j in hand.urdf.robot.joints if j.dynamics is not None}
    scene = build_scene(grasp, SceneOptions(damping="urdf", armature=0.002))
    expected = np.array([float(urdf[name]) for name in hand.joint_names])
    assert np.array_equal(scene.model.dof_damping[scene.joint_dof], expected)  # the URDF's, e.g. 3 and 10
    assert np.all(scene.model.dof_armature[scene.joint_dof] == 0.002)
    assert np.all(scene.model.dof_frictionloss[scene.joint_dof] == 0.0)  # the URDF's joint friction is left out
    one = build_scene(grasp, SceneOptions(damping={"joint_0.0": 0.2}))
    assert one.model.dof_damping[one.joint_dof][0] == 0.2 and one.model.dof_damping[one.joint_dof][1] == 0.05
    with pytest.raises(InvalidInputError, match="timestep"):
        SceneOptions(timestep=0.0)
    with pytest.raises(InvalidInputError, match=r"damping\.joint_99"):
        build_scene(grasp, SceneOptions(damping={"joint_99": 1.0}))


def test_motors_are_clipped_to_the_effort_limits(grasps):
    grasp, x, _ = grasps["three_finger_sphere"]
    scene = build_scene(grasp)
    upper = np.asarray(grasp.effort_limits)
    assert np.array_equal(scene.model.actuator_forcerange[scene.actuators], np.stack([-upper, upper], axis=1))
    assert upper[grasp.joint_names.index("f0_j1")] == 0.8  # the document's override
    big = torque_command(grasp, 100 * x)
    assert big.clipped and np.all(np.abs(big.torques) <= upper)
    data = scene.initial_state()
    data.ctrl[scene.actuators] = big.requested  # MuJoCo clips what it is given, too
    mujoco.mj_step(scene.model, data)
    assert np.allclose(data.actuator_force[scene.actuators], big.torques)


# ---------------------------------------------------------------------------------------------
# What MuJoCo cannot pose, and the command line


def test_sfcl_has_no_mujoco_counterpart(grasps):
    _, _, doc = grasps["allegro_sphere"]
    contacts = [dict(c, model="sfcl") for c in doc["contacts"]]
    grasp = hand_grasp_from_document({**doc, "contacts": contacts}, EXAMPLES)
    with pytest.raises(SimulationError, match=r"contacts\[0\]\.model.*no MuJoCo counterpart"):
        build_scene(grasp)


def test_an_object_without_mass_cannot_be_simulated(grasps):
    _, _, doc = grasps["three_finger_sphere"]
    obj = {k: v for k, v in doc["object"].items() if k != "mass"}
    grasp = hand_grasp_from_document({**doc, "object": obj}, EXAMPLES)
    with pytest.raises(SimulationError, match="object.mass"):
        build_scene(grasp)


def test_the_animation_moves_the_object_as_simulated(grasps):
    pytest.importorskip("meshcat")
    import umsgpack

    from handgrasp.sim.animation import animate_simulation

    grasp, x, doc = grasps["three_finger_sphere"]
    heavy = _variant(doc, mass_factor=10.0)
    result = simulate(build_scene(heavy), torque_command(grasp, x), 0.3)
    view = animate_simulation(heavy, result)
    packed = [umsgpack.unpackb(c) for c in view.recorder.packed_commands()]
    animation = next(c for c in packed if c["type"] == "set_animation")
    clips = {a["path"]: a["clip"] for a in animation["animations"]}
    obj = next(clip for path, clip in clips.items() if path.endswith("/object"))
    tracks = {t["name"]: t["keys"][-1]["value"] for t in obj["tracks"]}
    t, (qx, qy, qz, qw) = np.array(tracks[".position"]), tracks[".quaternion"]
    R = np.array(
        [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
            [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
            [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
        ]
    )
    # the node's transform takes the object (drawn at its start) to where MuJoCo has it at the end
    start, end = result.trajectory.object_positions[0], result.trajectory.object_positions[-1]
    assert np.allclose(R @ start + t, end, atol=1e-9)
    assert np.linalg.norm(end - start) > 1e-3  # [m]: it did move


def test_simulate_command_json_and_html(tmp_path, capsys):
    pytest.importorskip("meshcat")
    from handgrasp.cli import main

    page = tmp_path / "motion.html"
    assert main(["simulate", str(THREE), "--duration", "0.3", "--json", "--html", str(page)]) == 0
    out = json.loads(capsys.readouterr().out)
    sim = out["simulation"]
    assert sim["holds"] is True and sim["duration"] == pytest.approx(0.3)
    assert [c["finger"] for c in sim["contacts"]] == ["f0", "f1", "f2"]
    assert page.read_text().startswith("<!DOCTYPE html>")
    # a bad force: exit 2 and one line naming it
    assert main(["simulate", str(THREE), "--force", "1", "2"]) == 2
    assert "force" in capsys.readouterr().err
