"""Native against cvxpy (Clarabel, tight tolerances) on randomized grasps, 2 to 8 contacts.

Tolerances (issue 2): objective 1e-6 relative, forces 1e-5 (relative to the largest force
component), the same yes/no wherever the reference margin is clear of zero (1e-6 relative).
"""

from __future__ import annotations

import numpy as np
import pytest

from handgrasp import (
    Bounds,
    CapacityProblem,
    ExistenceProblem,
    ForceClosureProblem,
    OptimizationProblem,
    get_solver,
)
from tests.problems import random_grasp, random_interior_force

SEEDS = range(24)


@pytest.fixture(scope="module")
def solvers():
    return get_solver("native"), get_solver("cvxpy", form="soc", tol=1e-10), get_solver("cvxpy", form="lmi", tol=1e-10)


def case(seed: int):
    rng = np.random.default_rng(1000 + seed)
    k = 2 + seed % 7  # 2..8 contacts
    g = random_grasp(rng, k)
    kind = seed % 3
    if kind == 0:
        bounds = Bounds()
    elif kind == 1:
        bounds = Bounds(-4.0, 4.0)
    else:
        n = 2 * k
        J = rng.normal(size=(g.m, n)) * 0.05
        gravity = rng.normal(size=n) * 0.02
        bounds = Bounds(-6.0, 6.0, J, gravity, -np.full(n, 0.3), np.full(n, 0.3))
    return rng, g, bounds


def clear(margin: float, scale: float) -> bool:
    return abs(margin) > 1e-6 * max(1.0, scale)


@pytest.mark.parametrize("seed", SEEDS)
def test_force_closure_agrees(solvers, seed):
    native, soc, _ = solvers
    _, g, _ = case(seed)
    a = native.force_closure(ForceClosureProblem(g))
    b = soc.force_closure(ForceClosureProblem(g))
    assert a.rank == b.rank
    assert not np.isnan(b.margin), f"the reference gave no margin ({b.status})"
    if np.isfinite(b.margin):
        assert a.margin == pytest.approx(b.margin, abs=1e-6)
    else:
        assert a.margin == b.margin
    if clear(b.margin, 1.0):
        assert a.has_force_closure == b.has_force_closure


@pytest.mark.parametrize("seed", SEEDS)
def test_existence_agrees_on_feasible_and_random_wrenches(solvers, seed):
    native, soc, _ = solvers
    rng, g, bounds = case(seed)
    wrenches = [g.G @ random_interior_force(rng, g), rng.normal(size=6) * 3]
    for F in wrenches:
        problem = ExistenceProblem(g, bounds, F)
        a, b = native.existence(problem), soc.existence(problem)
        scale = max(1.0, np.abs(F).max())
        assert not np.isnan(b.margin), f"the reference gave no margin ({b.status})"
        if not np.isfinite(b.margin):  # -inf: the wrench is outside range(G), for both
            assert a.margin == b.margin and not a.feasible
        if clear(b.margin, scale):
            assert a.feasible == b.feasible, (a.margin, b.margin)
        if np.isfinite(b.margin) and b.margin > -1e300:
            assert a.margin == pytest.approx(b.margin, abs=1e-6 * scale)
        if a.feasible:
            assert a.check().ok(1e-7, scale)
        else:
            assert a.verify_certificate(1e-7)


@pytest.mark.parametrize("seed", SEEDS)
def test_maxdet_agrees(solvers, seed):
    native, soc, lmi = solvers
    rng, g, bounds = case(seed)
    F = g.G @ random_interior_force(rng, g, fill=0.3, normal_range=(0.2, 0.6))
    problem = OptimizationProblem(g, bounds, F, rng.uniform(0.5, 2.0, g.k))
    a = native.optimization(problem)
    b = soc.optimization(problem)
    assert a.status == "optimal"
    if b.status != "optimal":
        # Clarabel's known failure here (counted in test_reference_failures_are_few): native's
        # answer is still checked, on its own (G x = F, inside the cones, within the bounds)
        assert b.status == "inaccurate", b.status
        assert a.check().ok(1e-7, max(1.0, np.abs(F).max()))
        return
    assert a.objective == pytest.approx(b.objective, rel=1e-6, abs=1e-6)
    scale = np.abs(a.force).max()
    assert np.abs(a.force - b.force).max() <= 1e-5 * max(1.0, scale)
    if seed % 4 == 0:  # the paper's LMI form (log_det on PSD blocks) too
        c = lmi.optimization(problem)
        assert a.objective == pytest.approx(c.objective, rel=1e-6, abs=1e-6)
    # native's own optimum is no worse than the reference's force, evaluated exactly
    from handgrasp.solvers.native.solver import objective_value

    assert a.objective <= objective_value(problem, b.force) + 1e-9 * max(1.0, abs(a.objective))


@pytest.mark.parametrize("seed", SEEDS[::2])
def test_linear_objective_agrees(solvers, seed):
    native, soc, _ = solvers
    rng, g, bounds = case(seed)
    F = g.G @ random_interior_force(rng, g)
    problem = OptimizationProblem(g, bounds, F, objective="linear")
    a, b = native.optimization(problem), soc.optimization(problem)
    assert a.status == "optimal"
    if b.status != "optimal":  # counted in test_reference_failures_are_few; native checked on its own
        assert b.status == "inaccurate", b.status
        assert a.check().ok(1e-7, max(1.0, np.abs(F).max()))
        return
    assert a.objective == pytest.approx(b.objective, rel=1e-6, abs=1e-7)


@pytest.mark.parametrize("seed", SEEDS[::2])
def test_capacity_agrees(solvers, seed):
    native, soc, _ = solvers
    rng, g, bounds = case(seed)
    if bounds.is_empty:
        bounds = Bounds(-3.0, 3.0)
    d = rng.normal(size=6)
    problem = CapacityProblem(g, bounds, d)
    a, b = native.capacity(problem), soc.capacity(problem)
    if b.status == "optimal" and a.status == "optimal":
        assert a.capacity == pytest.approx(b.capacity, rel=1e-6, abs=1e-7)
    else:
        assert a.status == b.status or a.status == "no_interior", (a.status, b.status, a.capacity, b.capacity)


def test_reference_failures_are_few(solvers):
    """The MAXDET comparisons above skip the seeds where the reference (Clarabel) reports
    ``inaccurate``: those are counted here, so that a reference that stops answering fails."""
    native, soc, _ = solvers
    failed = []
    for seed in SEEDS:
        rng, g, bounds = case(seed)
        F = g.G @ random_interior_force(rng, g, fill=0.3, normal_range=(0.2, 0.6))
        b = soc.optimization(OptimizationProblem(g, bounds, F, rng.uniform(0.5, 2.0, g.k)))
        if b.status != "optimal":
            failed.append((seed, b.status))
    for seed in SEEDS[::2]:
        rng, g, bounds = case(seed)
        F = g.G @ random_interior_force(rng, g)
        b = soc.optimization(OptimizationProblem(g, bounds, F, objective="linear"))
        if b.status != "optimal":
            failed.append((seed, b.status))
    assert len(failed) <= 4, failed  # 4 MAXDET seeds of 24 (Clarabel 'inaccurate') when written
