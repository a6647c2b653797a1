"""The native solver against closed forms, independent KKT checks and its own batch mode."""

from __future__ import annotations

import numpy as np
import pytest

from handgrasp import (
    Bounds,
    CapacityProblem,
    ExistenceProblem,
    ForceClosureProblem,
    OptimizationProblem,
    check_existence,
    check_force_closure,
    cone_basis_matrices,
    lmi_matrix,
    optimize_forces,
    wrench_capacity,
)
from handgrasp.solvers.native.solver import NativeSolver
from tests.problems import equator_triangle, random_grasp, random_interior_force, single_finger, sphere_poles


@pytest.mark.parametrize("model, margin", [("sfce", 0.5), ("sfcl", 0.25)])
def test_two_soft_fingers_at_the_poles_have_force_closure(model, margin):
    r = check_force_closure(sphere_poles(model, mu=0.5))
    assert r.has_force_closure and r.rank == 6
    assert r.margin == pytest.approx(margin, abs=1e-8)
    x = r.internal_force
    assert x[2] == pytest.approx(0.5, abs=1e-8) and x[6] == pytest.approx(0.5, abs=1e-8)
    assert r.check().ok(1e-9)


def test_two_point_contacts_at_the_poles_have_rank_five_and_no_closure():
    r = check_force_closure(sphere_poles("pcwf", mu=0.5))
    assert r.rank == 5 and not r.has_force_closure
    assert r.margin == pytest.approx(0.25, abs=1e-8)  # mu / 2, but rank 5


@pytest.mark.parametrize("model, n", [("sfce", 8), ("sfcl", 14), ("pcwf", 6)])
@pytest.mark.parametrize("d", [0.1, 1.0, 10.0])
def test_maxdet_squeeze_at_the_poles_closed_form(model, n, d):
    r = optimize_forces(sphere_poles(model), np.zeros(6), weights=[d, d])
    assert r.status == "optimal"
    c = n / (2 * d)
    normal = r.force[[2, 5 if model == "pcwf" else 6]]
    assert normal == pytest.approx([c, c], rel=1e-9)
    off = np.delete(r.force, [2, 5 if model == "pcwf" else 6])
    assert np.abs(off).max() < 1e-9 * c


def test_smaller_weights_squeeze_harder_as_in_the_paper_fig_2():
    normals = [optimize_forces(sphere_poles("sfcl"), np.zeros(6), weights=[d, d]).force[2] for d in (10, 1, 0.1)]
    assert normals[0] < normals[1] < normals[2]


def test_equator_triangle_closed_forms():
    g = equator_triangle("pcwf", mu=0.5)
    r = optimize_forces(g, np.zeros(6), weights=[2.0, 2.0, 2.0])
    assert r.force[2::3] == pytest.approx([1.5, 1.5, 1.5], rel=1e-9)  # c = 3 / d
    cap = wrench_capacity(g, [0, 0, 1, 0, 0, 0], Bounds(-10, 10))
    assert cap.status == "optimal"
    assert cap.capacity == pytest.approx(3 * 0.5 * 10, rel=1e-8)
    assert cap.check().ok(1e-7, scale=10)


def test_pulling_a_single_finger_is_infeasible_with_a_verified_certificate():
    g = single_finger("pcwf")
    r = check_existence(g, [0, 0, -1, 0, 0, 0])
    assert not r.feasible and r.status == "infeasible"
    assert r.verify_certificate()
    y = r.certificate.y
    assert y / np.linalg.norm(y) == pytest.approx([0, 0, -1, 0, 0, 0], abs=1e-6)


def test_a_boundary_force_is_feasible_but_has_no_interior():
    mu = 0.5
    g = single_finger("pcwf", mu=mu)
    F = g.G @ np.array([mu, 0, 1.0])
    ex = check_existence(g, F)
    assert ex.feasible and abs(ex.margin) < 1e-8
    opt = optimize_forces(g, F)
    # on the cone's boundary ln det P is undefined: MAXDET has no optimum to report
    assert opt.status == "no_interior" and opt.force is None


def independent_certificate_check(result, rng, samples=4000):
    """s.x >= 0 on sampled x of the cones (boundary rays), and y.F - nu.b > 0: no x exists."""
    p = result.problem
    g = p.grasp
    A, b, _ = p.inequalities
    cert = result.certificate
    s = A.T @ cert.nu - g.G.T @ cert.y
    gap = cert.y @ p.wrench - cert.nu @ b
    assert gap > 0
    for _ in range(samples // 100):
        X = np.array([random_interior_force(rng, g, fill=1.0) for _ in range(100)])
        assert (X @ s).min() >= -1e-7 * np.abs(X @ s).max()


def test_existence_certificates_under_box_bounds_verify_independently():
    rng = np.random.default_rng(11)
    solver = NativeSolver()
    checked = 0
    for _ in range(30):
        g = random_grasp(rng, int(rng.integers(2, 6)))
        F = rng.normal(size=6) * 30
        r = solver.existence(ExistenceProblem(g, Bounds(-5, 5), F))
        assert r.status in ("optimal", "infeasible")
        if r.feasible:
            assert r.check().ok(1e-7, scale=5)
        else:
            assert r.verify_certificate(1e-7)
            independent_certificate_check(r, rng)
            checked += 1
    assert checked >= 5


def test_maxdet_optimum_satisfies_kkt_computed_with_lapack():
    """Null-space gradient of w.x - ln det P(x): w_l - tr(P^-1 S_l), with P inverted by LAPACK."""
    rng = np.random.default_rng(2)
    for _ in range(10):
        g = random_grasp(rng, int(rng.integers(2, 7)))
        F = g.G @ random_interior_force(rng, g)
        r = optimize_forces(g, F, weights=rng.uniform(0.5, 2, g.k))
        assert r.status == "optimal"
        P_inv = np.linalg.inv(lmi_matrix(g.contacts, r.force))
        grad = r.problem.weight_vector.copy()
        at = 0
        for c, off in zip(g.contacts, g.offsets[:-1]):
            S = cone_basis_matrices(c)
            q = S.shape[1]
            block = P_inv[at : at + q, at : at + q]
            grad[off : off + c.dim] -= np.einsum("ij,lji->l", block, S)
            at += q
        reduced = g.null_space.T @ grad
        assert np.abs(reduced).max() < 1e-8 * max(1.0, np.abs(grad).max())
        assert r.check().ok(1e-9, scale=np.abs(F).max())


def test_bounded_maxdet_is_feasible_and_better_than_random_feasible_points():
    rng = np.random.default_rng(4)
    from handgrasp.solvers.native.solver import objective_value

    for _ in range(8):
        g = random_grasp(rng, 4)
        x_in = random_interior_force(rng, g)
        F = g.G @ x_in
        bounds = Bounds(-2.5, 2.5)
        r = optimize_forces(g, F, bounds)
        if r.status != "optimal":
            continue
        assert r.check().ok(1e-8, scale=2.5)
        # any feasible point x_in + V z is no better
        for _ in range(50):
            z = rng.normal(size=g.null_space.shape[1]) * 0.3
            x = r.force + g.null_space @ z
            if r.problem.inequalities[0].size and (r.problem.inequalities[0] @ x > r.problem.inequalities[1]).any():
                continue
            assert objective_value(r.problem, x) >= r.objective - 1e-9


def test_compiled_maxdet_check_agrees_with_numpy():
    """The compiled vouching check (used on every native MAXDET answer) accepts and rejects the
    points the NumPy one does, and returns the same value to 1e-13 relative: optimal points,
    points scaled toward and past the cone boundary, out of equilibrium, past a bound, NaN."""
    pytest.importorskip("numba")
    from handgrasp.solvers.native.solver import checked_maxdet_objective

    rng = np.random.default_rng(21)
    seen = {"accepted": 0, "rejected": 0}
    for _ in range(12):
        g = random_grasp(rng, int(rng.integers(2, 5)))
        F = g.G @ random_interior_force(rng, g)
        for bounds in (None, Bounds(-2.5, 2.5)):
            r = optimize_forces(g, F, bounds)
            if r.status != "optimal":
                continue
            x = r.force
            V = g.null_space
            points = [x, x * (1 + 1e-7), x + V @ rng.normal(size=V.shape[1]) * 0.05, x + 1e-3, x * np.nan]
            points += [x + V @ rng.normal(size=V.shape[1]) * t for t in (0.5, 2.0, 10.0)]
            for y in points:
                a = checked_maxdet_objective(r.problem, y, compiled=True)
                b = checked_maxdet_objective(r.problem, y, compiled=False)
                assert (a is None) == (b is None)
                if a is None:
                    seen["rejected"] += 1
                else:
                    seen["accepted"] += 1
                    assert abs(a - b) <= 1e-13 * max(1.0, abs(b))
    assert seen["accepted"] >= 20 and seen["rejected"] >= 20, seen


def test_capacity_brackets_existence():
    rng = np.random.default_rng(8)
    for _ in range(6):
        g = random_grasp(rng, 3)
        d = rng.normal(size=6)
        cap = wrench_capacity(g, d, Bounds(-3, 3))
        if cap.status != "optimal" or cap.solver != "native":  # no interior: cvxpy answered (often 0)
            continue
        s = cap.capacity
        assert check_existence(g, (s - 1e-5 * abs(s)) * d, Bounds(-3, 3)).feasible
        assert not check_existence(g, (s + 1e-5 * abs(s) + 1e-9) * d, Bounds(-3, 3)).feasible


def test_batch_mode_equals_single_solves():
    rng = np.random.default_rng(9)
    solver = NativeSolver()
    models = ("pcwf", "sfce", "sfcl", "pcwf")
    grasps = []
    for _ in range(12):
        g = random_grasp(rng, 4)
        from handgrasp import Contact, Grasp

        g = Grasp(
            tuple(
                Contact(c.position, c.normal, m, c.mu, 0.05 if m != "pcwf" else None)
                for c, m in zip(g.contacts, models)
            )
        )
        grasps.append(g)
    problems = [OptimizationProblem(g, Bounds(-4, 4), g.G @ random_interior_force(rng, g)) for g in grasps]
    batch = solver.optimization_batch(problems)
    for p, rb in zip(problems, batch):
        rs = solver.optimization(p)
        assert rb.status == rs.status == "optimal"
        assert rb.objective == pytest.approx(rs.objective, rel=1e-10, abs=1e-10)
        assert np.allclose(rb.force, rs.force, atol=1e-7)
    fc = solver.force_closure_batch([ForceClosureProblem(g) for g in grasps])
    for g, r in zip(grasps, fc):
        assert r.margin == pytest.approx(solver.force_closure(ForceClosureProblem(g)).margin, abs=1e-9)
    caps = solver.capacity_batch([CapacityProblem(g, Bounds(-4, 4), np.array([0, 0, 1.0, 0, 0, 0])) for g in grasps])
    for g, r in zip(grasps, caps):
        single = solver.capacity(CapacityProblem(g, Bounds(-4, 4), np.array([0, 0, 1.0, 0, 0, 0])))
        assert r.status == single.status
        np.testing.assert_allclose(r.capacity, single.capacity, rtol=1e-8, equal_nan=True)


def test_answers_do_not_depend_on_the_tangent_axes():
    rng = np.random.default_rng(12)
    g = random_grasp(rng, 4)
    F = g.G @ random_interior_force(rng, g)
    from handgrasp import Grasp

    r1 = optimize_forces(g, F)
    g2 = Grasp(tuple(c.with_tangent(rng.normal(size=3)) for c in g.contacts))
    r2 = optimize_forces(g2, F)
    assert r1.objective == pytest.approx(r2.objective, rel=1e-9)
    assert check_force_closure(g).margin == pytest.approx(check_force_closure(g2).margin, abs=1e-9)


def test_maxdet_never_reports_a_point_outside_the_cones():
    """Regression: the compiled primal-dual path once converged to a force outside a cone (seed
    1500 of the property tests, a pcwf and an sfce finger); every fast path now falls back."""
    from handgrasp import Grasp
    from handgrasp.solvers.native import MaxdetBatchSolver

    rng = np.random.default_rng(1500)
    g = random_grasp(rng, int(rng.integers(2, 7)))
    F = g.G @ random_interior_force(rng, g) if rng.uniform() < 0.6 else rng.normal(size=6)
    g2 = Grasp(tuple(c.with_tangent(rng.normal(size=3)) for c in g.contacts))
    problem = OptimizationProblem(g, Bounds(), F)
    reference = NativeSolver(maxdet="barrier").optimization(problem)
    for solver in (NativeSolver(), NativeSolver(kernel="numpy")):
        r = solver.optimization(problem)
        assert r.status == "optimal" and np.isfinite(r.objective)
        assert r.objective == pytest.approx(reference.objective, rel=1e-9)
        assert r.check().min_cone_margin > 0
    status, x, objective, _ = NativeSolver().parametrized_maxdet(problem).solve_arrays(F)
    assert status == "optimal" and objective == pytest.approx(reference.objective, rel=1e-9)
    statuses, X, objectives, _ = MaxdetBatchSolver([problem, OptimizationProblem(g2, Bounds(), F)]).solve_arrays(
        np.array([F, F])
    )
    assert statuses == ["optimal", "optimal"]
    assert objectives == pytest.approx([reference.objective] * 2, rel=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_a_margin_at_its_cap_is_proven_by_the_force_returned(seed):
    """Existence stops once a point has every slack at or above the cap of 1: its force must
    then hold ``P(x) >= 1 I`` and every bound slack ``>= 1`` (eigenvalues by LAPACK, rows by
    hand), and cvxpy (Clarabel) must find the same margin of 1."""
    from handgrasp import get_solver

    rng = np.random.default_rng(40 + seed)
    g = random_grasp(rng, 3 + seed % 4, (("pcwf", "sfce", "sfcl")[seed % 3],))
    F = g.G @ random_interior_force(rng, g, fill=0.3, normal_range=(40.0, 80.0))
    bounds = Bounds(-600.0, 600.0)
    r = NativeSolver().existence(ExistenceProblem(g, bounds, F))
    reference = get_solver("cvxpy").existence(ExistenceProblem(g, bounds, F))
    assert reference.margin == pytest.approx(1.0, abs=1e-7)
    assert r.status == "optimal" and r.margin == pytest.approx(1.0, abs=1e-12)
    x = r.force
    assert np.allclose(g.G @ x, F, atol=1e-9 * max(1.0, np.abs(F).max()))
    assert np.linalg.eigvalsh(lmi_matrix(g.contacts, x)).min() >= 1.0 - 1e-9
    assert (600.0 - np.abs(x)).min() >= 1.0 - 1e-9
