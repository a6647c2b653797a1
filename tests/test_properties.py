"""Invariances as properties (Hypothesis): answers do not depend on how a grasp is written down."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from handgrasp import Bounds, Contact, Grasp, check_existence, check_force_closure, optimize_forces
from tests.problems import random_grasp, random_interior_force

seeds = st.integers(min_value=0, max_value=2**31 - 1)
SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def moved(grasp: Grasp, R: np.ndarray, d: np.ndarray) -> Grasp:
    return Grasp(
        tuple(Contact(R @ c.position + d, R @ c.normal, c.model, c.mu, c.mu_t, R @ c.tangent1) for c in grasp.contacts)
    )


def moved_wrench(F: np.ndarray, R: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The same physical wrench after the motion, about the (fixed) reference point."""
    f, tau = R @ F[:3], R @ F[3:]
    return np.concatenate([f, tau + np.cross(d, f)])


def same_margin(a: float, b: float, rel: float) -> bool:
    """Equal margins, -inf included (no internal force at all: both sides say so)."""
    return a == b or abs(a - b) <= rel * max(1.0, abs(a))


def setup(seed: int, k_max: int = 6):
    rng = np.random.default_rng(seed)
    g = random_grasp(rng, int(rng.integers(2, k_max + 1)))
    F = g.G @ random_interior_force(rng, g) if rng.uniform() < 0.6 else rng.normal(size=6)
    return rng, g, F


@SETTINGS
@given(seed=seeds)
def test_rigid_motion_of_the_whole_grasp(seed):
    rng, g, F = setup(seed)
    R = Rotation.random(random_state=seed).as_matrix()
    d = rng.normal(size=3)
    g2, F2 = moved(g, R, d), moved_wrench(F, R, d)
    bounds = Bounds(-3.0, 3.0)  # the box moves with the tangent axes: same problem
    a, b = check_existence(g, F, bounds), check_existence(g2, F2, bounds)
    assert same_margin(a.margin, b.margin, 1e-6)
    if abs(a.margin) > 1e-6:
        assert a.feasible == b.feasible
    fa, fb = check_force_closure(g), check_force_closure(g2)
    assert fa.rank == fb.rank and same_margin(fa.margin, fb.margin, 1e-7)
    if a.feasible and a.margin > 1e-6:
        oa, ob = optimize_forces(g, F, bounds), optimize_forces(g2, F2, bounds)
        assert abs(oa.objective - ob.objective) <= 1e-7 * max(1.0, abs(oa.objective))
        assert np.allclose(oa.force, ob.force, atol=1e-6 * max(1.0, np.abs(oa.force).max()))


@SETTINGS
@given(seed=seeds)
def test_choice_of_tangent_axes(seed):
    rng, g, F = setup(seed)
    g2 = Grasp(tuple(c.with_tangent(rng.normal(size=3)) for c in g.contacts))
    a, b = check_existence(g, F), check_existence(g2, F)
    assert same_margin(a.margin, b.margin, 1e-7)
    assert same_margin(check_force_closure(g).margin, check_force_closure(g2).margin, 1e-7)
    if a.feasible and a.margin > 1e-6:
        oa, ob = optimize_forces(g, F), optimize_forces(g2, F)
        assert abs(oa.objective - ob.objective) <= 1e-7 * max(1.0, abs(oa.objective))
        # the same physical forces, expressed in the other frames
        for ca, cb, xa, xb in zip(g.contacts, g2.contacts, g.split(oa.force), g2.split(ob.force)):
            assert np.allclose(ca.frame @ xa[:3], cb.frame @ xb[:3], atol=1e-6 * max(1.0, np.abs(oa.force).max()))


@SETTINGS
@given(seed=seeds)
def test_reordering_the_contacts(seed):
    rng, g, F = setup(seed)
    order = rng.permutation(g.k)
    g2 = Grasp(tuple(g.contacts[i] for i in order))
    bounds = Bounds(-3.0, 3.0)
    a, b = check_existence(g, F, bounds), check_existence(g2, F, bounds)
    assert same_margin(a.margin, b.margin, 1e-7)
    assert same_margin(check_force_closure(g).margin, check_force_closure(g2).margin, 1e-7)
    if a.feasible and a.margin > 1e-6:
        w = rng.uniform(0.5, 2, g.k)
        oa, ob = optimize_forces(g, F, bounds, w), optimize_forces(g2, F, bounds, w[order])
        assert abs(oa.objective - ob.objective) <= 1e-7 * max(1.0, abs(oa.objective))
        xa = g.split(oa.force)
        for j, i in enumerate(order):
            assert np.allclose(g2.split(ob.force)[j], xa[i], atol=1e-6 * max(1.0, np.abs(oa.force).max()))


@SETTINGS
@given(seed=seeds, factor=st.sampled_from([1e-3, 1e3, 25.4e-3, 1e2]))
def test_force_closure_does_not_depend_on_the_length_unit(seed, factor):
    rng, g, _ = setup(seed)
    g2 = Grasp(
        tuple(
            Contact(factor * c.position, c.normal, c.model, c.mu, None if c.mu_t is None else factor * c.mu_t, c.t1)
            for c in g.contacts
        )
    )
    a, b = check_force_closure(g), check_force_closure(g2)
    assert a.rank == b.rank
    assert same_margin(a.margin, b.margin, 1e-7)
    if abs(a.margin) > 1e-6:
        assert a.has_force_closure == b.has_force_closure


@SETTINGS
@given(seed=seeds, exponent=st.floats(min_value=-6, max_value=6))
def test_existence_without_bounds_is_invariant_under_positive_scaling(seed, exponent):
    rng, g, F = setup(seed)
    c = 10.0**exponent
    a, b = check_existence(g, F), check_existence(g, c * F)
    if abs(a.margin) > 1e-6 * max(1.0, np.abs(F).max()):
        assert a.feasible == b.feasible, (a.margin, b.margin)
    if not b.feasible:
        assert b.verify_certificate(1e-7)
