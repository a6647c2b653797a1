"""Derivatives of the answers with respect to the posture against central differences of the
same answers through the public API (each joint moved by 1e-5 rad, the contacts recomputed)."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest

from handgrasp import check_existence, check_force_closure, optimize_forces, wrench_capacity
from handgrasp.files.grasp_file import read_document
from handgrasp.files.hand_document import hand_grasp_from_document
from handgrasp.gradients import ANSWERS, grasp_derivatives, margin_gradient, posture_gradients
from handgrasp.hand.hand_grasp import grasp_at_posture

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
ALLEGRO, THREE = "allegro_sphere.yaml", "three_finger_sphere.yaml"
STEP = 1e-5
#: Other objects for the three-finger hand, where its sphere is (named in the overrides).
OBJECTS = {
    "box": {"type": "box", "size": [0.05, 0.05, 0.05], "position": [0.005, 0.002, 0.10], "mass": 0.05},
    "cylinder": {
        "type": "cylinder",
        "radius": 0.03,
        "height": 0.08,
        "position": [0.005, 0.002, 0.10],
        "orientation": {"rpy": [1.5707963, 0, 0]},
        "mass": 0.05,
    },
}


def _document(name: str, model: str, overrides: tuple = ()) -> dict:
    doc = read_document(EXAMPLES / name)
    overrides = dict(overrides)
    t1 = overrides.pop("t1", None)  # a first tangent given for every contact
    doc.update({k: OBJECTS[v] if k == "object" else v for k, v in overrides.items()})
    for c in doc["contacts"]:
        if t1 is not None:
            c["t1"] = list(t1)
        c["model"] = model
        if model == "pcwf":
            c.pop("mu_t", None)
        else:
            c.setdefault("mu_t", 0.005)
    return doc


@cache
def _case(name: str, model: str, overrides: tuple = ()):
    doc = _document(name, model, overrides)
    return doc, hand_grasp_from_document(doc, EXAMPLES)


def _at(doc: dict, hg, values: np.ndarray):
    """The grasp at other joint values, built as ``analyze`` builds it (``ik: false``)."""
    return grasp_at_posture(
        hg.posture.hand.at(values, check_limits=False),
        hg.object,
        hg.finger_contacts,
        gravity=hg.gravity,
        wrench=doc.get("wrench"),
        external_wrench=doc.get("external_wrench"),
        effort_limits=doc.get("effort_limits"),
        force_bounds=doc.get("force_bounds"),
        weights=doc.get("weights"),
    )


def _answers(hg) -> dict[str, np.ndarray]:
    bounds, task = hg.bounds, hg.payload_task()
    opt = optimize_forces(hg.grasp, hg.wrench, bounds, hg.weights, solver="native")
    return {
        "force_closure_margin": np.array(check_force_closure(hg.grasp, "native").margin),
        "existence_margin": np.array(check_existence(hg.grasp, hg.wrench, bounds, "native").margin),
        "payload": np.array(wrench_capacity(hg.grasp, task.direction, bounds, task.base, "native").capacity),
        "objective": np.array(opt.objective),
        "force": opt.force,
    }


def _central_differences(doc: dict, hg) -> dict[str, np.ndarray]:
    q0 = hg.posture.values
    out: dict[str, np.ndarray] = {}
    for k in range(q0.size):
        for sign in (1.0, -1.0):
            q = q0.copy()
            q[k] += sign * STEP
            for key, value in _answers(_at(doc, hg, q)).items():
                out.setdefault(key, np.zeros((q0.size,) + value.shape))[k] += sign * value / (2 * STEP)
    return out


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.mark.parametrize(
    "name, model, overrides",
    [
        (ALLEGRO, "sfce", ()),
        (THREE, "pcwf", ()),
        (THREE, "sfce", (("object", "box"),)),
        (THREE, "pcwf", (("object", "cylinder"),)),
    ],
)
def test_matrix_derivatives_match_central_differences(name, model, overrides):
    doc, hg = _case(name, model, overrides)
    d = grasp_derivatives(hg)
    q0 = hg.posture.values
    h = 1e-6
    for k in range(q0.size):
        plus, minus = (q0 + s * h * np.eye(q0.size)[k] for s in (1.0, -1.0))
        gp, gm = _at(doc, hg, plus), _at(doc, hg, minus)
        for exact, a, b in (
            (d.grasp_map[k], gp.grasp.G, gm.grasp.G),
            (d.jacobian[k], gp.jacobian, gm.jacobian),
            (d.gravity_torques[k], gp.gravity_torques, gm.gravity_torques),
        ):
            fd = (a - b) / (2 * h)
            assert np.abs(exact - fd).max() <= 1e-6 * max(np.abs(fd).max(), 1e-3)


CASES = [
    (ALLEGRO, "pcwf", ()),
    (ALLEGRO, "sfcl", ()),
    (ALLEGRO, "sfce", (("effort_limits", 0.3),)),  # the efforts limit existence and payload
    (THREE, "sfce", ()),
    (THREE, "sfcl", ()),
    (THREE, "pcwf", (("force_bounds", (-1.5, 1.5)),)),  # the box limits the payload
    (THREE, "pcwf", (("force_bounds", (-1.5, 1.5)), ("t1", (0.3, 1.0, 0.2)))),  # the box in turned frames
    (THREE, "sfce", (("object", "box"),)),  # contacts on faces
    (THREE, "pcwf", (("object", "cylinder"),)),  # on the side of a lying cylinder
]


@pytest.mark.parametrize("name, model, overrides", CASES)
def test_answer_gradients_match_central_differences(name, model, overrides):
    doc, hg = _case(name, model, overrides)
    grads = posture_gradients(hg, "native")
    fd = _central_differences(doc, hg)
    differentiable = [a for a in ANSWERS if grads.answer(a).differentiable]
    assert {"force_closure_margin", "payload", "objective"} <= set(differentiable)
    for a in differentiable:
        assert _relative(grads.answer(a).gradient, fd[a]) <= 1e-5, a
        assert set(grads.answer(a).as_dict()) == set(hg.joint_names)
    assert grads.force.gradient is not None
    assert _relative(grads.force.gradient, fd["force"]) <= 1e-5


def test_existence_margin_capped_at_one_has_a_reason():
    _, hg = _case(ALLEGRO, "sfce")
    grads = posture_gradients(hg, "native")
    assert grads.existence_margin.value == pytest.approx(1.0)
    assert grads.existence_margin.gradient is None
    assert "capped at 1" in grads.existence_margin.reason
    assert grads.to_json()["existence_margin"] is None
    assert "capped" in grads.to_json()["reasons"]["existence_margin"]


def test_effort_limits_move_the_existence_margin():
    """With tight efforts the existence margin is set by torque rows: J and g(q) move it."""
    _, hg = _case(ALLEGRO, "sfce", (("effort_limits", 0.3),))
    grads = posture_gradients(hg, "native")
    assert grads.existence_margin.value < 1.0 and grads.existence_margin.differentiable


def test_margin_gradient_does_not_depend_on_the_tangent_axes():
    doc, hg = _case(THREE, "pcwf")
    base = margin_gradient(hg, "native")
    doc2 = dict(doc)
    doc2["contacts"] = [dict(c, t1=[0.3, 1.0, 0.2]) for c in doc["contacts"]]
    turned = margin_gradient(hand_grasp_from_document(doc2, EXAMPLES), "native")
    assert turned.value == pytest.approx(base.value, rel=1e-9)
    np.testing.assert_allclose(turned.gradient, base.gradient, rtol=1e-7, atol=1e-9)


def test_no_wrench_no_existence_gradient():
    doc = _document(THREE, "pcwf", (("external_wrench", None),))
    doc["object"] = {k: v for k, v in doc["object"].items() if k != "mass"}
    hg = hand_grasp_from_document(doc, EXAMPLES)
    grads = posture_gradients(hg, "native")
    assert grads.existence_margin.gradient is None and grads.existence_margin.reason == "no wrench given"
    assert grads.objective.gradient is None and grads.force.gradient is None
    assert grads.force_closure_margin.differentiable


def test_numerical_surface_derivatives_match_the_sphere_closed_form():
    """Shapes other than spheres take central differences of their surface query: on a sphere
    (a subclass, so the closed form is not used) they must agree with the closed form."""
    from handgrasp.gradients.matrix_derivatives import surface_derivatives
    from handgrasp.hand.objects import Pose, Sphere

    class Ball(Sphere):
        pass

    pose = Pose(np.array([0.01, -0.02, 0.05]))
    centre = np.array([0.05, 0.01, 0.09])
    exact = surface_derivatives(Sphere(0.03, pose=pose), centre)
    numeric = surface_derivatives(Ball(0.03, pose=pose), centre)
    for a, b in zip(exact, numeric):
        np.testing.assert_allclose(b, a, atol=1e-7 * np.abs(a).max())


def test_importing_the_package_leaves_pinocchio_for_later():
    import subprocess
    import sys

    code = "import sys, handgrasp.gradients, handgrasp.gradients.command; print('pinocchio' in sys.modules)"
    assert (
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
        == "False"
    )


@pytest.mark.parametrize(
    "shape, centre",
    [
        ("box", [0.041, 0.01, -0.005]),  # off a face
        ("box", [0.04, 0.035, 0.002]),  # off an edge
        ("box", [0.04, 0.036, 0.03]),  # off a corner
        ("cylinder", [0.04, 0.012, 0.01]),  # off the side
        ("cylinder", [0.01, 0.005, 0.06]),  # off a cap
        ("cylinder", [0.035, 0.01, 0.06]),  # off the rim
    ],
)
def test_box_and_cylinder_surface_derivatives_match_central_differences(shape, centre):
    from handgrasp.gradients.matrix_derivatives import SURFACE_STEP, surface_derivatives
    from handgrasp.hand.objects import Box, Cylinder, Pose

    pose = Pose.from_rpy([0.01, 0.02, -0.01], [0.3, -0.2, 0.5])
    obj = Box(np.array([0.06, 0.05, 0.04]), pose=pose) if shape == "box" else Cylinder(0.03, 0.1, pose=pose)
    c = pose.transform_point(np.array(centre))
    assert obj.closest_surface(c).distance > 0
    dp, dn = surface_derivatives(obj, c)
    h = SURFACE_STEP
    for a in range(3):
        e = np.zeros(3)
        e[a] = h
        plus, minus = obj.closest_surface(c + e), obj.closest_surface(c - e)
        np.testing.assert_allclose(dp[:, a], (plus.point - minus.point) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(
            dn[:, a], (plus.normal - minus.normal) / (2 * h), atol=1e-5 * max(1, np.abs(dn).max())
        )


def test_two_point_contacts_have_no_closure_derivative():
    """Two point contacts: rank(G) = 5, the equilibrium rows are dependent: a reason, no number."""
    doc = _document(THREE, "pcwf")
    doc["contacts"] = doc["contacts"][:2]
    doc["weights"] = [1, 1]
    hg = hand_grasp_from_document(doc, EXAMPLES)
    closure = margin_gradient(hg, "native")
    assert hg.grasp.rank == 5
    assert closure.gradient is None and "rank(G) = 5" in closure.reason
