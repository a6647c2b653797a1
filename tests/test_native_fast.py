"""The native MAXDET fast path: numba and NumPy kernels agree, warm starts, reusable models,
and the fallback to the barrier method keeps every status."""

from __future__ import annotations

import numpy as np
import pytest

from handgrasp import Bounds, OptimizationProblem
from handgrasp.solvers.native import MaxdetBatchSolver, MaxdetSolver, NativeSolver
from handgrasp.solvers.native import maxdet as _maxdet
from tests.problems import random_grasp, random_interior_force, single_finger, sphere_poles


def cases(seed: int, count: int = 9):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        k = 2 + i % 5
        g = random_grasp(rng, k)
        F = g.G @ random_interior_force(rng, g, fill=0.3, normal_range=(0.2, 0.6))
        if i % 3 == 0:
            bounds = Bounds()
        elif i % 3 == 1:
            bounds = Bounds(-4.0, 4.0)
        else:
            n = 2 * k
            bounds = Bounds(
                -6.0,
                6.0,
                rng.normal(size=(g.m, n)) * 0.05,
                rng.normal(size=n) * 0.02,
                -np.full(n, 0.3),
                np.full(n, 0.3),
            )
        out.append(OptimizationProblem(g, bounds, F, rng.uniform(0.5, 2.0, k)))
    return out


def test_primal_dual_agrees_with_the_barrier_method():
    fast, barrier = NativeSolver(), NativeSolver(maxdet="barrier")
    for p in cases(1):
        a, b = fast.optimization(p), barrier.optimization(p)
        assert a.status == b.status == "optimal"
        assert a.objective == pytest.approx(b.objective, rel=1e-9, abs=1e-9)
        assert a.objective <= b.objective + 1e-10 * max(1.0, abs(b.objective))
        assert np.abs(a.force - b.force).max() <= 1e-6 * max(1.0, np.abs(b.force).max())
        assert a.check().ok(1e-8, scale=max(1.0, np.abs(p.wrench).max()))
        assert a.history is not None and a.history.shape[1] == p.grasp.k


def test_numba_and_numpy_kernels_give_the_same_answers():
    pytest.importorskip("numba")
    a_solver, b_solver = NativeSolver(kernel="numba"), NativeSolver(kernel="numpy")
    problems = cases(2)
    for a, b in zip(a_solver.optimization_batch(problems), b_solver.optimization_batch(problems)):
        assert a.status == b.status == "optimal"
        assert a.iterations == b.iterations
        assert a.objective == pytest.approx(b.objective, rel=1e-11, abs=1e-11)
        assert np.abs(a.force - b.force).max() <= 1e-9 * max(1.0, np.abs(b.force).max())


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_reusable_model_with_warm_starts(kernel):
    if kernel == "numba":
        pytest.importorskip("numba")
    p = cases(3, 3)[1]  # a box
    model = MaxdetSolver(p, kernel=kernel, warm_start=True)
    ref = NativeSolver(maxdet="barrier")
    counts = []
    for i in range(6):
        F = p.wrench * (1.0 + 0.01 * i)
        status, x, objective, iterations = model.solve_arrays(F)
        r = ref.optimization(OptimizationProblem(p.grasp, p.bounds, F, p.weights))
        assert status == "optimal"
        assert objective == pytest.approx(r.objective, rel=1e-9, abs=1e-9)
        assert np.abs(x - r.force).max() <= 1e-6 * max(1.0, np.abs(r.force).max())
        counts.append(iterations)
    assert max(counts[1:]) < counts[0]  # warm starts need fewer iterations
    result = model.solve(p.wrench)
    assert result.status == "optimal" and result.check().ok(1e-8, scale=4.0)


def test_warm_start_argument_of_the_solver():
    solver = NativeSolver()
    p = cases(4, 3)[1]
    cold = solver.optimization(p)
    F = p.wrench * 1.01
    p2 = OptimizationProblem(p.grasp, p.bounds, F, p.weights)
    warm = solver.optimization(p2, warm_start=cold.force)
    again = solver.optimization(p2)
    assert warm.objective == pytest.approx(again.objective, rel=1e-10, abs=1e-10)
    outside = solver.optimization(p2, warm_start=-cold.force)  # not in the cones: a cold start
    assert outside.objective == pytest.approx(again.objective, rel=1e-10, abs=1e-10)
    batch = solver.optimization_batch([p2, p2], warm_start=[cold.force, None])
    assert [r.status for r in batch] == ["optimal", "optimal"]


def test_batch_model_equals_single_solves():
    problems = [p for p in cases(5, 12) if p.bounds.is_empty]
    solver = NativeSolver()
    model = MaxdetBatchSolver([p for p in problems if p.grasp.k == problems[0].grasp.k])
    subset = model.templates
    statuses, X, objective, _ = model.solve_arrays(np.array([p.wrench for p in subset]))
    for p, s, x, f in zip(subset, statuses, X, objective):
        r = solver.optimization(p)
        assert s == r.status == "optimal"
        assert f == pytest.approx(r.objective, rel=1e-10, abs=1e-10)
        assert np.allclose(x, r.force, atol=1e-9)


def test_the_fallback_keeps_the_statuses():
    solver = NativeSolver()
    g = single_finger("pcwf", mu=0.5)
    boundary = solver.optimization(OptimizationProblem(g, Bounds(), g.G @ np.array([0.5, 0, 1.0])))
    assert boundary.status == "no_interior"  # on the cone's boundary MAXDET is undefined
    pulled = solver.optimization(OptimizationProblem(g, Bounds(), np.array([0, 0, -1.0, 0, 0, 0])))
    assert pulled.status == "infeasible"
    poles = sphere_poles("sfce")
    squeezed = solver.optimization(OptimizationProblem(poles, Bounds(-0.1, 0.1), np.array([0, 0, 1.0, 0, 0, 0])))
    assert squeezed.status == "infeasible"  # the box cannot carry the load
    unbounded = solver.optimization(OptimizationProblem(poles, Bounds(), np.zeros(6), weights=[0.0, 0.0]))
    assert unbounded.status == "unbounded"
    model = MaxdetSolver(OptimizationProblem(poles, Bounds(-0.1, 0.1), np.zeros(6)))
    assert model.solve_arrays(np.array([0, 0, 1.0, 0, 0, 0]))[0] == "infeasible"


def test_kernel_option_is_checked():
    with pytest.raises(Exception, match="kernel"):
        NativeSolver(kernel="fortran")
    assert _maxdet.resolve_kernel("numpy") == "numpy"


def test_the_single_maxdet_path_equals_the_batch_bit_for_bit():
    """``maxdet.solve_one`` (the single question's lean path) against ``solve_problems`` on a
    batch of one: the same forces, iterations and history, to the bit, cold and warm."""
    pytest.importorskip("numba")
    from handgrasp.bench.runner import make_problems
    from handgrasp.solvers.native import maxdet

    compared = 0
    for k, model, bounds in ((3, "pcwf", "box"), (4, "sfce", "none"), (6, "sfcl", "box")):
        for p in make_problems(k, model, bounds, 3, seed=5):
            a, b = maxdet.solve_one(p, True), maxdet.solve_problems([p], "numba", True)[0]
            assert (a is None) == (b is None)
            if a is None:
                continue
            assert np.array_equal(a[0], b[0]) and a[1] == b[1] and np.array_equal(a[2], b[2])
            warm_a = maxdet.solve_one(p, False, b[0])
            warm_b = maxdet.solve_problems([p], "numba", False, [b[0]])[0]
            assert np.array_equal(warm_a[0], warm_b[0]) and warm_a[1] == warm_b[1]
            compared += 1
    assert compared >= 6
