"""Force closure, existence and the capacity by blocks per contact (solvers/native/blocks.py,
block_kernels.py, block_closure.py, block_existence.py, block_capacity.py), which grasps of many
components take: the same margins and capacities as the null-space kernels' (and, for the
closure, as cvxpy's: an independent route), forces that balance and sit in the cones and the
bounds, and the same answer to the bit alone and in a batch."""

from __future__ import annotations

import numpy as np
import pytest

from handgrasp import Bounds, CapacityProblem, ExistenceProblem, ForceClosureProblem, Grasp, get_solver
from handgrasp.bench.runner import _grasps_of, make_problems, perturbed_geometry
from handgrasp.solvers.native import blocks, single

pytestmark = pytest.mark.skipif(not get_solver("native").kernel == "numba", reason="the block kernels need numba")


def many_contact_grasps() -> list[Grasp]:
    """Random grasps of 10, 12 and 20 contacts of each model (30 components or more), some of
    them moved far from closure (normals turned outward on one side)."""
    out = []
    for k in (10, 12, 20):
        for model in ("pcwf", "sfce", "sfcl"):
            for i, p in enumerate(make_problems(k, model, "none", 2, seed=11)):
                g = p.grasp
                if i == 1 and k == 12:  # every normal into one half-space: no closure
                    P = np.array([c.position for c in g.contacts])
                    N = np.array([c.normal for c in g.contacts])
                    N[:, 2] = -np.abs(N[:, 2]) - 0.5
                    g = Grasp.from_arrays(P, N, [model] * k, [c.mu for c in g.contacts], [c.mu_t for c in g.contacts])
                out.append(g)
    return out


def null_space_answer(monkeypatch, problem):
    """The answer of the null-space kernels (the block path switched off)."""
    with monkeypatch.context() as patch:
        patch.setattr(blocks, "BLOCK_MIN_COMPONENTS", 10**9)
        return get_solver("native").force_closure(problem)


def test_block_margins_equal_the_null_space_kernels_and_are_physical(monkeypatch):
    solver = get_solver("native")
    calls = []
    real = single.force_closure_blocks
    monkeypatch.setattr(single, "force_closure_blocks", lambda *a: calls.append(1) or real(*a))
    answered = closures = 0
    for g in many_contact_grasps():
        problem = ForceClosureProblem(g)
        r = solver.force_closure(problem)
        ref = null_space_answer(monkeypatch, problem)
        assert (r.status, r.has_force_closure, r.rank) == (ref.status, ref.has_force_closure, ref.rank)
        # the same central point of the barrier path: margins to 1e-12, forces to 1e-7
        assert abs(r.margin - ref.margin) <= 1e-12 * max(1.0, abs(ref.margin))
        if ref.internal_force is not None:
            x = r.internal_force
            assert np.abs(x - ref.internal_force).max() <= 1e-7
            assert np.linalg.norm(g.G @ x) <= 1e-9 * max(1.0, g.length_scale)
            assert abs(x[g.normal_index].sum() - 1.0) <= 1e-9
            assert r.check().min_cone_margin >= min(r.margin, 0.0) - 1e-9
        answered += r.internal_force is not None
        closures += r.has_force_closure
    assert len(calls) == len(many_contact_grasps())  # every grasp went the block way first
    assert answered >= 16 and 0 < closures < answered


def _has_cvxpy() -> bool:
    try:
        import cvxpy  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.mark.skipif(not _has_cvxpy(), reason="needs cvxpy")
def test_block_margins_agree_with_cvxpy():
    native, reference = get_solver("native"), get_solver("cvxpy")
    for g in many_contact_grasps()[::3]:
        a = native.force_closure(ForceClosureProblem(g))
        b = reference.force_closure(ForceClosureProblem(g))
        assert a.has_force_closure == b.has_force_closure
        assert abs(a.margin - b.margin) <= 1e-7 * max(1.0, abs(b.margin))


def test_small_grasps_keep_the_null_space_kernels(monkeypatch):
    calls = []
    real = blocks.closure_margins
    monkeypatch.setattr(blocks, "closure_margins", lambda *a: calls.append(1) or real(*a))
    g = make_problems(4, "pcwf", "none", 1, seed=11)[0].grasp
    assert not blocks.uses_blocks(g.m)
    get_solver("native").force_closure(ForceClosureProblem(g))
    assert calls == []


def test_a_batch_of_many_contact_grasps_equals_each_grasp_alone(monkeypatch):
    solver = get_solver("native")
    # three moved copies of each grasp: groups of one layout, which the stacked path takes
    grasps = [m for g in many_contact_grasps() for m in _grasps_of(g, perturbed_geometry(g, 3))]
    calls = []
    real = blocks.closure_margins
    monkeypatch.setattr(blocks, "closure_margins", lambda Vt, *a: calls.append(Vt.shape[0]) or real(Vt, *a))
    batch = solver.force_closure_batch([ForceClosureProblem(g) for g in grasps])
    assert sum(n for n in calls if n > 1) >= 40  # the stacked path by blocks ran
    for g, r in zip(grasps, batch):
        alone = solver.force_closure(ForceClosureProblem(g))
        assert (r.status, r.has_force_closure, r.iterations) == (
            alone.status,
            alone.has_force_closure,
            alone.iterations,
        )
        assert np.asarray(r.margin).tobytes() == np.asarray(alone.margin).tobytes()
        if alone.internal_force is None:
            assert r.internal_force is None
        else:
            assert r.internal_force.tobytes() == alone.internal_force.tobytes()


def existence_problems() -> list[ExistenceProblem]:
    """Box-bounded existence problems of 10, 12 and 20 contacts of each model: the bench's
    feasible wrench, and the same wrench 30 times larger (a "no" or a thin margin)."""
    out = []
    for k in (10, 12, 20):
        for model in ("pcwf", "sfce", "sfcl"):
            for p in make_problems(k, model, "box", 2, seed=5):
                out += [ExistenceProblem(p.grasp, p.bounds, f * p.wrench) for f in (1.0, 30.0)]
    return out


def null_space_existence(monkeypatch, problem):
    with monkeypatch.context() as patch:
        patch.setattr(blocks, "BLOCK_MIN_COMPONENTS", 10**9)
        return get_solver("native").existence(problem)


def test_block_existence_equals_the_null_space_kernels_and_is_physical(monkeypatch):
    solver = get_solver("native")
    answered = []
    real = single.existence_blocks
    monkeypatch.setattr(single, "existence_blocks", lambda *a: answered.append(real(*a)) or answered[-1])
    yes = no = 0
    for problem in existence_problems():
        r = solver.existence(problem)
        ref = null_space_existence(monkeypatch, problem)
        assert (r.status, r.feasible) == (ref.status, ref.feasible)
        if r.feasible:
            assert abs(r.margin - ref.margin) <= 1e-12 * max(1.0, abs(ref.margin))
            assert np.abs(r.force - ref.force).max() <= 1e-6 * max(1.0, np.abs(ref.force).max())
            assert r.check().ok(1e-8, max(1.0, np.abs(problem.wrench).max()))
            assert r.check().min_bound_slack >= r.margin * (1 - 1e-9) - 1e-12  # every bound slack >= t
            yes += 1
        else:  # a "no" proven by the forces' central path, as the null-space path proves it
            assert r.status == "infeasible" and r.verify_certificate()
            assert abs(r.margin - ref.margin) <= 1e-9 * max(1.0, abs(ref.margin))
            no += 1
    assert yes >= 10 and no >= 8
    assert sum(a is not None for a in answered) == yes + no  # every answer came from the blocks


def test_effort_rows_keep_the_null_space_kernels(monkeypatch):
    """A joint-effort row reads the components of several contacts: dense rows, no blocks."""
    calls = []
    real = blocks.existence_margins
    monkeypatch.setattr(blocks, "existence_margins", lambda *a: calls.append(1) or real(*a))
    p = make_problems(12, "pcwf", "box", 1, seed=5)[0]
    J = np.random.default_rng(0).normal(size=(p.grasp.m, 6)) * 0.05
    bounds = Bounds.from_hand(-4.0, 4.0, J, np.zeros(6), np.full(6, 5.0))
    r = get_solver("native").existence(ExistenceProblem(p.grasp, bounds, p.wrench))
    assert r.feasible and calls == []


def test_a_batch_of_block_existence_problems_equals_each_alone(monkeypatch):
    solver = get_solver("native")
    problems = [  # yes and no, three moved copies of each
        ExistenceProblem(m, p.bounds, p.wrench)
        for p in existence_problems()[:12]
        for m in _grasps_of(p.grasp, perturbed_geometry(p.grasp, 3))
    ]
    calls = []
    real = blocks.existence_margins
    monkeypatch.setattr(blocks, "existence_margins", lambda Vt, *a: calls.append(Vt.shape[0]) or real(Vt, *a))
    batch = solver.existence_batch(problems)
    assert sum(n for n in calls if n > 1) >= 18  # the stacked path by blocks ran
    noes = 0
    for p, r in zip(problems, batch):
        alone = solver.existence(p)
        assert (r.status, r.feasible, r.iterations) == (alone.status, alone.feasible, alone.iterations)
        assert np.asarray(r.margin).tobytes() == np.asarray(alone.margin).tobytes()
        if alone.force is not None:
            assert r.force.tobytes() == alone.force.tobytes()
        if alone.certificate is not None:
            assert r.certificate.y.tobytes() == alone.certificate.y.tobytes()
            assert r.certificate.nu.tobytes() == alone.certificate.nu.tobytes()
            noes += 1
    assert noes >= 6


def capacity_problems() -> list[CapacityProblem]:
    """Box-bounded capacities of 10, 12 and 20 contacts of each model along the object's weight,
    from no base wrench and from the bench's wrench."""
    d = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    out = []
    for k in (10, 12, 20):
        for model in ("pcwf", "sfce", "sfcl"):
            for p in make_problems(k, model, "box", 2, seed=5):
                out += [CapacityProblem(p.grasp, p.bounds, d, base) for base in (np.zeros(6), p.wrench)]
    return out


def test_block_capacity_equals_the_null_space_kernels_and_is_physical(monkeypatch):
    solver = get_solver("native")
    calls = []
    real = blocks.capacity_margins
    monkeypatch.setattr(blocks, "capacity_margins", lambda *a: calls.append(real(*a)[0][0]) or real(*a))
    for problem in capacity_problems():
        r = solver.capacity(problem)
        with monkeypatch.context() as patch:
            patch.setattr(blocks, "BLOCK_MIN_COMPONENTS", 10**9)
            ref = solver.capacity(problem)
        assert r.status == ref.status
        assert abs(r.capacity - ref.capacity) <= 1e-10 * max(1.0, abs(ref.capacity))
        assert np.abs(r.force - ref.force).max() <= 1e-4 * max(1.0, np.abs(ref.force).max())
        # the force holds base + capacity * direction within the cones and the box
        held = problem.base_wrench + r.capacity * problem.direction
        assert r.check().ok(1e-8, max(1.0, np.abs(held).max()))
    assert calls.count(0) == len(capacity_problems())  # all answered by the blocks


def test_a_batch_of_block_capacities_equals_each_alone():
    solver = get_solver("native")
    problems = [
        CapacityProblem(m, p.bounds, p.direction, p.base_wrench)
        for p in capacity_problems()[::3]
        for m in _grasps_of(p.grasp, perturbed_geometry(p.grasp, 3))
    ]
    batch = solver.capacity_batch(problems)
    for p, r in zip(problems, batch):
        alone = solver.capacity(p)
        assert (r.status, r.iterations) == (alone.status, alone.iterations)
        assert np.asarray(r.capacity).tobytes() == np.asarray(alone.capacity).tobytes()
        assert r.force.tobytes() == alone.force.tobytes()
