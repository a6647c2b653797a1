"""The batch methods' stacked path (solvers/native/stacked.py) gives every problem the result
it gets alone, to the bit, and hands what it does not answer to the general path: groups of
other layouts, a group of one, a grasp with its own rank tolerance, rank-deficient grasps, a
wrench outside range(G), an existence "no" (which keeps its verified certificate). The answers
are checked against physics too: equilibrium, cones and bounds (ForceCheck)."""

from __future__ import annotations

import numpy as np
import pytest

from handgrasp import (
    Bounds,
    CapacityProblem,
    ExistenceProblem,
    ForceClosureProblem,
    Grasp,
    OptimizationProblem,
    get_solver,
)
from handgrasp.files.examples import example_grasp_path
from handgrasp.files.grasp_file import load_grasp_file
from handgrasp.solvers.native import maxdet, stacked
from tests.problems import equator_triangle, single_finger
from tests.stress_sets import FAMILIES

pytestmark = pytest.mark.skipif(not get_solver("native").kernel == "numba", reason="the stacked path needs numba")


def mixed_grasps() -> list[Grasp]:
    """Box grasps moved about (force closure, one layout), the same with other friction and
    models, a two-contact layout of low rank, a group of one, and a custom rank tolerance."""
    g = load_grasp_file(example_grasp_path("four_finger_box")).grasp
    P = np.array([c.position for c in g.contacts])
    N = np.array([c.normal for c in g.contacts])
    rng = np.random.default_rng(3)
    out = []
    for i in range(24):
        Pi = P + rng.normal(size=P.shape) * 3e-3
        Ni = N + rng.normal(size=N.shape) * (0.05 if i % 6 else 0.6)  # some far from closure
        if i % 3 == 0:
            out.append(Grasp.from_arrays(Pi, Ni, ["pcwf"] * 4, 0.3))
        elif i % 3 == 1:
            out.append(Grasp.from_arrays(Pi, Ni, ["sfce", "pcwf", "sfcl", "pcwf"], 0.5, [0.01, None, 0.02, None]))
        else:
            out.append(Grasp.from_arrays(Pi, Ni, ["pcwf"] * 4, 0.5))
    for i in range(4):  # two opposite contacts: rank 5 at most, never force closure
        d = rng.normal(size=3) * 1e-3
        out.append(
            Grasp.from_arrays(
                [[0.05, 0, 0] + d, [-0.05, 0, 0]], [[-1, 0, 0], [1, 0, 0.01 * i]], ["sfce"] * 2, 0.5, 0.01
            )
        )
    out.append(single_finger("pcwf"))  # a layout of its own: a group of one
    out.append(equator_triangle("pcwf"))
    out.append(Grasp(g.contacts, rank_rtol=1e-6))  # its own rank tolerance: the general path
    return out


def same(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return np.asarray(a).tobytes() == np.asarray(b).tobytes()


def test_force_closure_batch_equals_each_problem_alone(monkeypatch):
    solver = get_solver("native")
    grasps = mixed_grasps()
    calls = []
    real = stacked.closure_factored
    monkeypatch.setattr(stacked, "closure_factored", lambda f, *a: calls.append(f.G.shape[0]) or real(f, *a))
    batch = solver.force_closure_batch([ForceClosureProblem(g) for g in grasps])
    assert sorted(calls) == [4, 8, 8, 8]  # the stacked path ran on every group of two or more
    closures = 0
    for g, r in zip(grasps, batch):
        alone = solver.force_closure(ForceClosureProblem(g))
        assert r.problem.grasp is g
        assert (r.status, r.has_force_closure, r.rank, r.iterations, r.message) == (
            alone.status,
            alone.has_force_closure,
            alone.rank,
            alone.iterations,
            alone.message,
        )
        assert same(r.margin, alone.margin) and same(r.internal_force, alone.internal_force)
        if r.internal_force is not None:  # G x = 0 within the cones, normal components summing to 1
            x = r.internal_force
            assert np.linalg.norm(g.G @ x) <= 1e-9 * max(1.0, g.length_scale)
            assert abs(x[g.normal_index].sum() - 1.0) <= 1e-9
            assert r.check().min_cone_margin >= min(r.margin, 0.0) - 1e-9
        closures += r.has_force_closure
    assert 0 < closures < len(grasps)  # both answers occur


def hand_bounds(g: Grasp, rng: np.random.Generator, i: int) -> Bounds:
    """Bounds as a hand's: contact forces in a box, joint efforts ``|J^T x + g| <= effort`` with
    a Jacobian, gravity torques and limits of the grasp's own (each problem its own rows)."""
    n = 8
    J = rng.normal(size=(g.m, n)) * 0.05
    if i % 5 == 0:
        return Bounds(force_lower=-10.0, force_upper=10.0)
    return Bounds.from_hand(-10.0, 10.0, J, rng.normal(size=n) * 0.01, np.full(n, 0.3 + 0.2 * (i % 4)))


def test_existence_batch_equals_each_problem_alone():
    solver = get_solver("native")
    grasps = mixed_grasps()
    box = Bounds(force_lower=-10.0, force_upper=10.0)
    tight = Bounds(force_lower=-0.5, force_upper=0.5)  # the weight of 1 kg cannot be held
    rng = np.random.default_rng(5)
    problems = []
    for i, g in enumerate(grasps):
        bounds = (box, tight, Bounds(), hand_bounds(g, rng, i))[i % 4]
        wrench = np.array([0, 0, -9.81, 0, 0, 0]) + (rng.normal(size=6) * [1, 1, 1, 0.01, 0.01, 0.01] if i % 4 else 0)
        problems.append(ExistenceProblem(g, bounds, wrench))
    batch = solver.existence_batch(problems)
    answers = set()
    for prob, r in zip(problems, batch):
        alone = solver.existence(prob)
        assert (r.status, r.feasible, r.iterations, r.message) == (
            alone.status,
            alone.feasible,
            alone.iterations,
            alone.message,
        )
        assert same(r.margin, alone.margin) and same(r.force, alone.force)
        assert (r.certificate is None) == (alone.certificate is None)
        if r.feasible:
            scale = max(1.0, float(np.abs(r.force).max()))
            assert r.check().ok(tol=1e-7, scale=scale)
        elif r.status == "infeasible":  # a "no" comes with a certificate that verifies
            assert r.certificate.verify(prob.grasp, prob.wrench, prob.bounds)
        answers.add((r.status, bool(r.feasible)))
    assert {("optimal", True), ("infeasible", False)} <= answers


def test_capacity_batch_equals_each_problem_alone(monkeypatch):
    solver = get_solver("native")
    grasps = mixed_grasps()
    rng = np.random.default_rng(7)
    calls = []
    real = stacked.capacity_factored
    monkeypatch.setattr(stacked, "capacity_factored", lambda f, *a: calls.append(f.G.shape[0]) or real(f, *a))
    problems = []
    for i, g in enumerate(grasps):
        bounds = hand_bounds(g, rng, i) if i % 2 else Bounds(force_lower=-10.0, force_upper=10.0)
        direction = np.array([0, 0, -1.0, 0, 0, 0]) + rng.normal(size=6) * [0.3, 0.3, 0.1, 0.01, 0.01, 0.01]
        base = np.zeros(6) if i % 3 else np.array([0, 0, -2.0, 0, 0, 0])
        problems.append(CapacityProblem(g, bounds, direction, base))
    batch = solver.capacity_batch(problems)
    assert calls and sum(calls) >= 20  # most problems went the stacked way
    statuses = set()
    for prob, r in zip(problems, batch):
        alone = solver.capacity(prob)
        assert (r.status, r.iterations, r.message) == (alone.status, alone.iterations, alone.message)
        assert same(r.capacity, alone.capacity) and same(r.force, alone.force)
        if r.status == "optimal" and r.force is not None and np.isfinite(r.capacity):
            # the force holds base + s d within the cones and bounds (a physical check)
            wrench = prob.base_wrench + r.capacity * prob.direction
            scale = max(1.0, float(np.abs(r.force).max()))
            assert np.linalg.norm(prob.grasp.G @ r.force - wrench) <= 1e-7 * scale
            A, b, _ = prob.inequalities
            assert np.all(A @ r.force - b <= 1e-7 * scale)
        statuses.add(r.status)
    assert "optimal" in statuses


def test_later_batches_reuse_each_grasps_svd(monkeypatch):
    """A batch keeps each grasp's SVD (``Grasp._svd``); later batches on those grasps (a sweep
    asks three questions of each) factor none again and answer as on fresh grasps, to the bit."""
    solver = get_solver("native")
    grasps = mixed_grasps()[:24]
    fresh = mixed_grasps()[:24]
    box = Bounds(force_lower=-10.0, force_upper=10.0)
    weight = np.array([0, 0, -9.81, 0, 0, 0])
    solver.force_closure_batch([ForceClosureProblem(g) for g in grasps])
    assert all("_svd" in g.__dict__ for g in grasps)
    factored = []
    real = stacked.factor_maps
    monkeypatch.setattr(stacked, "factor_maps", lambda G, L: factored.append(G.shape[0]) or real(G, L))
    again = solver.existence_batch([ExistenceProblem(g, box, weight) for g in grasps])
    capacities = solver.capacity_batch([CapacityProblem(g, box, -weight / 9.81, np.zeros(6)) for g in grasps])
    assert factored == []  # every SVD was kept
    first = solver.existence_batch([ExistenceProblem(g, box, weight) for g in fresh])
    assert factored == [8, 8, 8]  # fresh grasps: each of the three layouts factored
    fresh_capacities = solver.capacity_batch([CapacityProblem(g, box, -weight / 9.81, np.zeros(6)) for g in fresh])
    for a, b in zip(again + capacities, first + fresh_capacities):
        assert (a.status, a.iterations, a.message) == (b.status, b.iterations, b.message)
        assert same(a.force, b.force)
        assert same(getattr(a, "margin", None), getattr(b, "margin", None))
        assert same(getattr(a, "capacity", None), getattr(b, "capacity", None))
    assert any(r.feasible for r in again) and any(np.isfinite(r.capacity) for r in capacities)


def test_maxdet_batch_equals_each_problem_alone(monkeypatch):
    solver = get_solver("native")
    grasps = mixed_grasps()
    rng = np.random.default_rng(11)
    calls = []
    real = stacked.maxdet_factored
    monkeypatch.setattr(stacked, "maxdet_factored", lambda f, *a: calls.append(f.G.shape[0]) or real(f, *a))
    box = Bounds(force_lower=-10.0, force_upper=10.0)
    problems = []
    for i, g in enumerate(grasps):
        bounds = (box, hand_bounds(g, rng, i), Bounds())[i % 3]
        wrench = np.array([0, 0, -4.0, 0, 0, 0]) + rng.normal(size=6) * [0.5, 0.5, 0.5, 0.01, 0.01, 0.01]
        objective = "linear" if i == 7 else "maxdet"  # another objective: the general path
        problems.append(OptimizationProblem(g, bounds, wrench, objective=objective))
    batch = solver.optimization_batch(problems)
    assert calls and sum(calls) >= 20
    statuses = set()
    for prob, r in zip(problems, batch):
        alone = solver.optimization(prob)
        assert (r.status, r.iterations, r.message) == (alone.status, alone.iterations, alone.message)
        if prob.objective == "linear":  # the general path; alone it records its history (another
            # route through the barrier method): the same optimum, not the same bits
            assert abs(r.objective - alone.objective) <= 1e-9 * max(1.0, abs(alone.objective))
            continue
        assert same(r.objective, alone.objective) and same(r.force, alone.force)
        if r.status == "optimal":
            scale = max(1.0, float(np.abs(r.force).max()))
            assert r.check().ok(tol=1e-7, scale=scale)  # equilibrium, inside the cones, bounds
        statuses.add(r.status)
    assert "optimal" in statuses and len(statuses) > 1


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_stress_families_in_batches_equal_each_problem_alone(family):
    """The stress sets' grasps (many contacts, extreme friction, magnitudes and lengths,
    degenerate layouts) asked the four questions in batches: every answer is the one the
    problem gets alone, to the bit (the stress checks against cvxpy ask one at a time)."""
    solver = get_solver("native")
    rng = np.random.default_rng(sum(map(ord, family)))
    cases = list(FAMILIES[family](rng, 6))
    d = np.array([0.1, -0.2, 1.0, 0.01, 0.0, -0.01])
    questions = (
        (lambda c: ForceClosureProblem(c.grasp), solver.force_closure_batch, solver.force_closure, "margin"),
        (lambda c: ExistenceProblem(c.grasp, c.bounds, c.wrench), solver.existence_batch, solver.existence, "margin"),
        (
            lambda c: OptimizationProblem(c.grasp, c.bounds, c.wrench),
            solver.optimization_batch,
            solver.optimization,
            "force",
        ),
        (lambda c: CapacityProblem(c.grasp, c.bounds, d * c.scale), solver.capacity_batch, solver.capacity, "capacity"),
    )
    for make, batch, alone, field in questions:
        problems = [make(c) for c in cases]
        for prob, r in zip(problems, batch(problems)):
            a = alone(prob)
            assert r.status == a.status and r.iterations == a.iterations, (family, field, r.status, a.status)
            if field == "force" and a.force is not None and maxdet.solve_one(prob) is None:
                # MAXDET by the barrier fallback: alone, solver.optimization records the history,
                # another route through the same Newton steps (a few roundings apart)
                assert np.abs(r.force - a.force).max() <= 1e-12 * np.abs(a.force).max(), family
                continue
            assert same(getattr(r, field), getattr(a, field)), (family, field)


def test_batch_results_carry_every_field_as_the_constructor_stores_them():
    """The stacked path builds its results with ``of_fields`` (no dataclass ``__init__``): each
    has exactly the fields the constructor would store, and a missing one is an error."""
    import dataclasses

    from handgrasp.core.results import CapacityResult, ExistenceResult, ForceClosureResult, OptimizationResult

    solver = get_solver("native")
    spec = load_grasp_file(example_grasp_path("four_finger_box"))
    grasps = mixed_grasps()[:8]
    F, B, d = np.asarray(spec.wrench, float), spec.bounds, np.array([0, 0, -1.0, 0, 0, 0])
    results = (
        solver.force_closure_batch([ForceClosureProblem(g) for g in grasps])
        + solver.existence_batch([ExistenceProblem(g, B, F) for g in grasps])
        + solver.capacity_batch([CapacityProblem(g, B, d) for g in grasps])
        + solver.optimization_batch([OptimizationProblem(g, B, F) for g in grasps])
    )
    for r in results:
        fields = {f.name: getattr(r, f.name) for f in dataclasses.fields(r)}
        assert set(vars(r)) >= set(fields)  # (cached values may come on top)
        rebuilt = type(r)(**fields)
        assert vars(rebuilt).keys() == fields.keys()
        assert r.to_json() == rebuilt.to_json()
    for cls in (ForceClosureResult, ExistenceResult, CapacityResult, OptimizationResult):
        with pytest.raises(TypeError, match="message"):
            cls.of_fields(status="optimal", solver="native", iterations=1, solve_time=0.0, problem=None)
