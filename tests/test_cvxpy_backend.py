"""The cvxpy backend against closed forms, against itself in its two forms, and against
independent computations (certificates, bisection, a second solver).

Tolerances, and why:
- objectives and margins: 1e-6 relative between the LMI and SOC forms, 1e-4 relative against SCS;
- MAXDET forces: Clarabel's MAXDET optimum is flat (docs/solvers.md): at tol 1e-10 the objective is
  right to ~1e-10 but the forces only to ~1e-5, so closed-form forces are checked to 1e-5 with
  Clarabel at tol 1e-12 (measured <= 1.2e-6), and to 1e-7 with SCS at eps 1e-8;
- certificates: ``Certificate.verify`` at its default 1e-9; sampled
  ``s.x >= -1e-12 (1 + |A^T nu| + |G^T y|) |x|``; and an independent SOCP's ``min s.x`` over
  the cones (``|x|_inf <= 1``) ``>= -1e-7``.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from handgrasp import (
    Bounds,
    CapacityProblem,
    ExistenceProblem,
    ForceClosureProblem,
    Grasp,
    InvalidInputError,
    OptimizationProblem,
    SolverNotAvailableError,
    get_solver,
    lmi_matrix,
)
from handgrasp.solvers.cvxpy_backend import CvxpySolver, ParametrizedMaxdet
from tests.problems import (
    MODELS,
    equator_triangle,
    random_grasp,
    random_interior_force,
    single_finger,
    sphere_poles,
)

LMI = CvxpySolver(form="lmi")
SOC = CvxpySolver(form="soc")
FORMS = {"lmi": LMI, "soc": SOC}
#: Clarabel at 1e-12: the MAXDET forces to ~1e-6 (~1e-5 at 1e-10); it may then say
#: "optimal_inaccurate" (docs/solvers.md: the answers are still right), so both statuses are accepted.
TIGHT = {"lmi": CvxpySolver(form="lmi", tol=1e-12), "soc": CvxpySolver(form="soc", tol=1e-12)}
SOLVED = ("optimal", "inaccurate")


def rel(a: float, b: float) -> float:
    return abs(a - b) / max(1.0, abs(b))


def slogdet_objective(problem: OptimizationProblem, x: np.ndarray) -> float:
    """``w^T x - ln det P(x)`` from a dense determinant of the full LMI matrix (independent)."""
    sign, logdet = np.linalg.slogdet(lmi_matrix(problem.grasp.contacts, x))
    assert sign > 0
    return float(problem.weight_vector @ x) - logdet


def random_case(seed: int) -> tuple[Grasp, np.ndarray]:
    rng = np.random.default_rng(seed)
    k = 2 + seed % 5
    while True:
        grasp = random_grasp(rng, k)
        if k > 2 or grasp.rank >= 5:
            break
    return grasp, grasp.G @ random_interior_force(rng, grasp)


# ---------------------------------------------------------------------------------------------
# LMI form vs SOC form


@pytest.mark.parametrize("seed", range(10))
def test_lmi_and_soc_forms_agree_on_random_grasps(seed: int) -> None:
    grasp, F = random_case(seed)
    problem = OptimizationProblem(grasp, wrench=F, weights=np.linspace(0.5, 2.0, grasp.k))
    a, b = LMI.optimization(problem), SOC.optimization(problem)
    assert a.status == b.status == "optimal", (a.message, b.message)
    assert rel(a.objective, b.objective) < 1e-6
    # the reported objective is the closed form; a dense slogdet of P(x) gives the same
    assert rel(a.objective, slogdet_objective(problem, a.force)) < 1e-9
    assert np.allclose(a.force, b.force, atol=1e-4 * max(1.0, np.abs(a.force).max()))
    for result in (a, b):
        assert result.check().ok(1e-7, scale=max(1.0, np.abs(F).max()))
        assert result.solver == "cvxpy" and result.iterations > 0 and result.solve_time > 0
    # the SOCP of Remark 1 and the existence margin under a box
    linear = OptimizationProblem(grasp, wrench=F, objective="linear")
    la, lb = LMI.optimization(linear), SOC.optimization(linear)
    assert la.status == lb.status == "optimal"
    assert rel(la.objective, lb.objective) < 1e-6
    existence = ExistenceProblem(grasp, Bounds(-3.0, 3.0), F)
    ea, eb = LMI.existence(existence), SOC.existence(existence)
    assert abs(ea.margin - eb.margin) < 1e-6
    assert ea.feasible == eb.feasible


@pytest.mark.parametrize("seed", [2, 3, 4])
def test_forms_agree_on_closure_margin(seed: int) -> None:
    grasp, _ = random_case(seed)
    a = LMI.force_closure(ForceClosureProblem(grasp))
    b = SOC.force_closure(ForceClosureProblem(grasp))
    assert a.rank == b.rank == grasp.rank
    assert abs(a.margin - b.margin) < 1e-6
    assert a.has_force_closure == b.has_force_closure
    if a.has_force_closure:
        check = a.check()
        assert check.equilibrium < 1e-7 and check.min_cone_margin > 0


def test_answers_do_not_depend_on_the_tangent_axes() -> None:
    grasp, F = random_case(7)
    rng = np.random.default_rng(70)
    turned = Grasp(tuple(c.with_tangent(rng.normal(size=3)) for c in grasp.contacts))
    assert not np.allclose(turned.G, grasp.G)
    for solver in (LMI, SOC):
        a = solver.optimization(OptimizationProblem(grasp, wrench=F))
        b = solver.optimization(OptimizationProblem(turned, wrench=F))
        assert rel(a.objective, b.objective) < 1e-6
        ca = solver.force_closure(ForceClosureProblem(grasp))
        cb = solver.force_closure(ForceClosureProblem(turned))
        assert abs(ca.margin - cb.margin) < 1e-6


# ---------------------------------------------------------------------------------------------
# Closed forms


@pytest.mark.parametrize("form", ["lmi", "soc"])
@pytest.mark.parametrize("model", ["sfce", "sfcl"])
def test_soft_fingers_at_the_poles_have_force_closure(form: str, model: str) -> None:
    mu = 0.5
    result = FORMS[form].force_closure(ForceClosureProblem(sphere_poles(model, mu=mu)))
    assert result.status == "optimal"
    assert result.rank == 6 and result.has_force_closure
    expected_margin = 0.5 if model == "sfce" else mu / 2
    assert abs(result.margin - expected_margin) < 1e-7
    assert np.allclose(result.internal_force, [0, 0, 0.5, 0, 0, 0, 0.5, 0], atol=1e-6)


@pytest.mark.parametrize("form", ["lmi", "soc"])
def test_point_fingers_at_the_poles_have_no_force_closure(form: str) -> None:
    mu = 0.7
    result = FORMS[form].force_closure(ForceClosureProblem(sphere_poles("pcwf", mu=mu)))
    assert result.rank == 5 and not result.has_force_closure
    assert abs(result.margin - mu / 2) < 1e-7  # the squeeze still has a margin
    assert "rank" in result.message


def test_triangle_has_force_closure_and_one_finger_has_none() -> None:
    assert LMI.force_closure(ForceClosureProblem(equator_triangle("pcwf"))).has_force_closure
    one = SOC.force_closure(ForceClosureProblem(single_finger()))
    assert one.status == "infeasible" and not one.has_force_closure and one.margin == -np.inf


#: ln det of a block with only x3 = c: (n_c, constant): ln det = n_c ln c + constant(mu)
LOG_DET_SQUEEZE = {
    "sfce": lambda mu: (4, 0.0),
    "sfcl": lambda mu: (7, 6 * np.log(mu)),
    "pcwf": lambda mu: (3, 3 * np.log(mu)),
}


@pytest.mark.parametrize("form", ["lmi", "soc"])
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("weights", [(1.0, 1.0), (2.0, 3.0)])
def test_maxdet_squeeze_at_the_poles(form: str, model: str, weights: tuple[float, float]) -> None:
    """F = 0: tangential = torsion = 0 and x3 = c on both, sum_i (d_i c - n_c ln c - const)."""
    mu = 0.6
    grasp = sphere_poles(model, mu=mu, mu_t=0.05)
    n_c, const = LOG_DET_SQUEEZE[model](mu)
    c = 2 * n_c / sum(weights)
    expected = sum(weights) * c - 2 * (n_c * np.log(c) + const)
    result = TIGHT[form].optimization(OptimizationProblem(grasp, weights=weights))
    assert result.status in SOLVED, result.message
    assert rel(result.objective, expected) < 1e-8
    x = result.force
    assert np.allclose(x[grasp.normal_index], c, rtol=1e-5)
    assert np.abs(np.delete(x, grasp.normal_index)).max() < 1e-5 * c


def test_maxdet_squeeze_forces_with_scs() -> None:
    """SCS gets the MAXDET forces far closer than Clarabel (docs/solvers.md): 1e-7 on the closed form."""
    solver = CvxpySolver(solver="SCS", form="soc", tol=1e-8)
    for model in MODELS:
        grasp = sphere_poles(model)
        n_c, _ = LOG_DET_SQUEEZE[model](0.5)
        result = solver.optimization(OptimizationProblem(grasp, weights=[2.0, 3.0]))
        assert result.status == "optimal"
        assert np.allclose(result.force[grasp.normal_index], 2 * n_c / 5.0, rtol=1e-7)


@pytest.mark.parametrize("form", ["lmi", "soc"])
def test_maxdet_squeeze_in_the_triangle(form: str) -> None:
    """Three pcwf fingers, F = 0, equal weights d: x3 = 3/d, objective 3 d c - 9 ln(mu c)."""
    mu, d = 0.4, 1.5
    grasp = equator_triangle("pcwf", mu=mu)
    c = 3 / d
    result = TIGHT[form].optimization(OptimizationProblem(grasp, weights=d))
    assert result.status in SOLVED, result.message
    assert rel(result.objective, 3 * d * c - 9 * np.log(mu * c)) < 1e-8
    assert np.allclose(result.force[grasp.normal_index], c, rtol=1e-5)


@pytest.mark.parametrize("form", ["lmi", "soc"])
def test_user_constraint_caps_the_squeeze(form: str) -> None:
    """With x3 <= 1 on the first finger (unconstrained optimum 4), both squeeze at exactly 1."""
    solver = CvxpySolver(form=form, constraints=lambda x: [x[2] <= 1.0])
    grasp = sphere_poles("sfce")
    result = solver.optimization(OptimizationProblem(grasp))
    assert result.status == "optimal"
    assert np.allclose(result.force[grasp.normal_index], 1.0, atol=1e-6)
    assert rel(result.objective, 2.0) < 1e-8  # 2 (1 - 4 ln 1)


@pytest.mark.parametrize("form", ["lmi", "soc"])
def test_capacity_closed_forms(form: str) -> None:
    h, mu, mu_t = 10.0, 0.5, 0.05
    solver = FORMS[form]
    for model in ("sfce", "sfcl"):  # torque about the axis: 2 mu_t h
        r = solver.capacity(CapacityProblem(sphere_poles(model, mu, mu_t), Bounds(-h, h), [0, 0, 0, 0, 0, 1]))
        assert r.status == "optimal" and rel(r.capacity, 2 * mu_t * h) < 1e-7
    r = solver.capacity(CapacityProblem(equator_triangle("pcwf", mu), Bounds(-h, h), [0, 0, 1, 0, 0, 0]))
    assert r.status == "optimal" and rel(r.capacity, 3 * mu * h) < 1e-7
    assert r.check().ok(1e-6, scale=h)


# ---------------------------------------------------------------------------------------------
# Existence and its certificates


def dual_cone_min(grasp: Grasp, s: np.ndarray) -> float:
    """``min s.x`` over the cones with ``|x|_inf <= 1``, the cones written from the physical
    inequalities of the cone table of docs/concepts.md (not the backend's LMIs or arrow pieces)."""
    x = cp.Variable(grasp.m)
    constraints = [cp.norm(x, "inf") <= 1]
    for c, start in zip(grasp.contacts, grasp.offsets[:-1], strict=True):
        xi = x[int(start) : int(start) + c.dim]
        if c.model == "pcwf":
            constraints.append(cp.norm(xi[:2]) <= c.mu * xi[2])
        elif c.model == "sfce":
            constraints.append(cp.norm(cp.hstack([xi[0] / c.mu, xi[1] / c.mu, xi[3] / c.mu_t])) <= xi[2])
        else:
            constraints.append(cp.norm(xi[:2]) / c.mu + cp.abs(xi[3]) / c.mu_t <= xi[2])
    problem = cp.Problem(cp.Minimize(s @ x), constraints)
    problem.solve(solver="CLARABEL")
    assert problem.status == "optimal"
    return float(problem.value)


def assert_certificate_proves(result, n_samples: int = 400) -> None:
    p = result.problem
    grasp, F, bounds = p.grasp, p.wrench, p.bounds
    cert = result.certificate
    assert cert is not None, result.message
    assert cert.verify(grasp, F, bounds)
    A, b, _ = bounds.inequalities(grasp.m)
    s = A.T @ cert.nu - grasp.G.T @ cert.y
    gap = float(cert.y @ F - cert.nu @ b)
    assert gap > 1e-6
    assert np.all(cert.nu >= 0)
    assert abs(np.sqrt(cert.y @ cert.y + cert.nu @ cert.nu) - 1.0) < 1e-12  # normalized
    # 1. samples inside the cones (and the bounds, where there are any): s.x >= 0, so none of them
    #    can have G x = F and A x <= b, which would give s.x = nu.A x - y.F <= nu.b - y.F < 0
    s_scale = 1.0 + np.linalg.norm(A.T @ cert.nu) + np.linalg.norm(grasp.G.T @ cert.y)
    shrink = A.shape[0] > 0 and bool(np.all(b > 0))  # x = 0 meets the bounds: scale into them
    rng = np.random.default_rng(1)
    for i in range(n_samples):
        x = random_interior_force(rng, grasp, fill=1.0 if i % 2 else 0.9, normal_range=(0.0, 3.0))
        if shrink:
            Ax = A @ x
            x *= min(1.0, float(np.min(np.where(Ax > 0, b / np.maximum(Ax, 1e-300), np.inf))))
        tiny = 1e-12 * s_scale * np.linalg.norm(x)
        assert s @ x >= -tiny
        if shrink or A.shape[0] == 0:  # x meets the bounds, so G x != F: y.G x <= nu.b < y.F
            assert np.all(A @ x <= b + 1e-12)
            assert cert.y @ (grasp.G @ x) <= cert.nu @ b + tiny < cert.y @ F
    # 2. an independent SOCP: s lies in the dual cone
    assert dual_cone_min(grasp, s) >= -1e-7


@pytest.mark.parametrize("form", ["lmi", "soc"])
def test_triangle_cannot_lift_beyond_its_capacity(form: str) -> None:
    """Lifting capacity 3 mu h = 15 with the box [-10, 10]: 20 is infeasible, 14 feasible."""
    grasp, box = equator_triangle("pcwf", 0.5), Bounds(-10.0, 10.0)
    no = FORMS[form].existence(ExistenceProblem(grasp, box, [0, 0, 20, 0, 0, 0]))
    assert no.status == "infeasible" and not no.feasible and no.margin < 0 and no.force is None
    assert_certificate_proves(no)
    assert {label for label, _ in no.certificate.active_bounds(box, grasp.m)} >= {
        "x_upper[2]",
        "x_upper[5]",
        "x_upper[8]",  # the three normal forces at their bound
    }
    yes = FORMS[form].existence(ExistenceProblem(grasp, box, [0, 0, 14, 0, 0, 0]))
    assert yes.feasible and yes.margin > 0 and yes.certificate is None
    assert yes.check().ok(1e-7, scale=10)


@pytest.mark.parametrize("form", ["lmi", "soc"])
def test_pulling_a_single_finger_is_infeasible(form: str) -> None:
    grasp = single_finger("sfce")
    result = FORMS[form].existence(ExistenceProblem(grasp, wrench=[0, 0, -1, 0, 0, 0]))
    assert result.status == "infeasible" and result.certificate.nu.size == 0
    assert np.allclose(result.certificate.y, [0, 0, -1, 0, 0, 0], atol=1e-6)
    assert_certificate_proves(result)


def test_wrench_outside_the_range_of_g() -> None:
    grasp = sphere_poles("pcwf")  # rank 5: no torque about z
    result = SOC.existence(ExistenceProblem(grasp, Bounds(-1, 1), [0, 0, 0, 0.2, 0, 1.0]))
    assert result.status == "infeasible" and result.iterations == 0
    assert "range" in result.message
    assert np.allclose(result.certificate.y, [0, 0, 0, 0, 0, 1])
    assert_certificate_proves(result, n_samples=50)


@pytest.mark.parametrize("seed", range(8))
def test_random_infeasible_wrenches_come_with_certificates(seed: int) -> None:
    """A force box, joint-effort bounds (random Jacobian, small gravity), or no bounds at all."""
    grasp, _ = random_case(seed + 20)
    rng = np.random.default_rng(seed)
    F = rng.normal(size=6)
    F = grasp.G @ np.linalg.lstsq(grasp.G, F, rcond=None)[0]  # keep it in range(G)
    kind = seed % 3
    if kind == 0:
        bounds, F = Bounds(-2.0, 2.0), F * 50.0 / np.linalg.norm(F)  # far beyond the box
    elif kind == 1:
        n = 4
        J = rng.normal(size=(grasp.m, n))
        bounds = Bounds(
            jacobian=J,
            gravity=0.1 * rng.normal(size=n),
            effort_lower=-np.ones(n),
            effort_upper=np.ones(n),
        )
        F = F * 20.0 / np.linalg.norm(F)
    else:  # two point fingers (no force closure), no bounds: the fingers would have to pull
        grasp, bounds = random_grasp(rng, 2, models=("pcwf",)), Bounds()
        F = grasp.G @ -random_interior_force(rng, grasp)
    for solver in (LMI, SOC):
        result = solver.existence(ExistenceProblem(grasp, bounds, F))
        assert result.status == "infeasible" and not result.feasible, result.margin
        assert_certificate_proves(result, n_samples=100)


# ---------------------------------------------------------------------------------------------
# Capacity against bisection on existence


def bisect_capacity(solver: CvxpySolver, grasp: Grasp, bounds: Bounds, direction: np.ndarray, hi: float) -> float:
    lo = 0.0
    assert solver.existence(ExistenceProblem(grasp, bounds, lo * direction)).feasible
    assert not solver.existence(ExistenceProblem(grasp, bounds, hi * direction)).feasible
    while hi - lo > 1e-7 * hi:
        mid = 0.5 * (lo + hi)
        if solver.existence(ExistenceProblem(grasp, bounds, mid * direction)).feasible:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("seed", [0, 1])
def test_capacity_matches_bisection_on_existence(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    grasp = random_grasp(rng, 4)
    direction = rng.normal(size=6)
    bounds = Bounds(-5.0, 5.0)
    result = SOC.capacity(CapacityProblem(grasp, bounds, direction))
    assert result.status == "optimal" and result.capacity > 0
    bisected = bisect_capacity(SOC, grasp, bounds, direction, hi=4 * result.capacity)
    assert abs(result.capacity - bisected) / result.capacity < 1e-5
    assert (
        abs(LMI.capacity(CapacityProblem(grasp, bounds, direction)).capacity - result.capacity) < 1e-6 * result.capacity
    )


def test_capacity_unbounded_and_infeasible() -> None:
    r = SOC.capacity(CapacityProblem(sphere_poles("sfce"), direction=[1, 0, 0, 0, 0, 0]))
    assert r.status == "unbounded" and r.capacity == np.inf
    r = LMI.capacity(CapacityProblem(single_finger(), direction=[0, 0, 0, 0, 0, 1], base_wrench=[0, 0, -1, 0, 0, 0]))
    assert r.status == "infeasible" and r.capacity == -np.inf


# ---------------------------------------------------------------------------------------------
# Statuses


@pytest.mark.parametrize("form", ["lmi", "soc"])
def test_optimization_statuses(form: str) -> None:
    solver = FORMS[form]
    # zero weights and an internal squeeze: -ln det decreases without limit
    r = solver.optimization(OptimizationProblem(sphere_poles("sfce"), weights=[0.0, 0.0]))
    assert r.status == "unbounded" and r.objective == -np.inf
    # a zero weight on one finger only: the squeeze costs d_2 x3 and stays bounded
    r = solver.optimization(OptimizationProblem(sphere_poles("sfce"), weights=[0.0, 1.0]))
    assert r.status == "optimal" and np.allclose(r.force[[2, 6]], 8.0, rtol=1e-4)
    # pulling the finger: infeasible
    r = solver.optimization(OptimizationProblem(single_finger(), wrench=[0, 0, -1, 0, 0, 0]))
    assert r.status == "infeasible" and r.force is None
    # the only force sits on the cone's boundary: feasible, no interior
    mu = 0.5
    F = [mu, 0, 1, 0, -mu, 0]
    assert solver.existence(ExistenceProblem(single_finger(mu=mu), wrench=F)).feasible
    r = solver.optimization(OptimizationProblem(single_finger(mu=mu), wrench=F))
    assert r.status == "no_interior", r.message
    # ... while the SOCP of Remark 1 is fine with it
    r = solver.optimization(OptimizationProblem(single_finger(mu=mu), wrench=F, objective="linear"))
    assert r.status == "optimal" and np.allclose(r.force, [mu, 0, 1], atol=1e-6)


def test_solver_errors_become_a_status() -> None:
    nonconvex = CvxpySolver(constraints=lambda x: [cp.square(x[0]) == 1])  # not DCP
    result = nonconvex.optimization(OptimizationProblem(sphere_poles("sfce")))
    assert result.status == "solver_error" and "DCP" in result.message
    result = CvxpySolver(constraints=lambda x: [x[99] >= 0]).force_closure(ForceClosureProblem(sphere_poles()))
    assert result.status == "solver_error" and not result.has_force_closure
    if "OSQP" not in cp.installed_solvers():
        pytest.skip("OSQP (a QP solver without cones) is not installed")
    result = CvxpySolver(solver="OSQP").optimization(OptimizationProblem(sphere_poles("sfce")))
    assert result.status == "solver_error" and "OSQP" in result.message


# ---------------------------------------------------------------------------------------------
# Solvers and options


def test_scs_agrees_with_clarabel() -> None:
    grasp, F = random_case(4)
    box = Bounds(-4.0, 4.0)
    for form in ("lmi", "soc"):
        scs = CvxpySolver(solver="scs", form=form, tol=1e-8)
        assert scs.solver == "SCS"
        clarabel = FORMS[form]
        problem = OptimizationProblem(grasp, box, F)
        a, b = clarabel.optimization(problem), scs.optimization(problem)
        assert a.status == b.status == "optimal"
        assert rel(b.objective, a.objective) < 1e-4
        assert np.allclose(a.force, b.force, atol=1e-4 * np.abs(a.force).max())
        fa, fb = (
            clarabel.force_closure(ForceClosureProblem(grasp)),
            scs.force_closure(ForceClosureProblem(grasp)),
        )
        assert abs(fa.margin - fb.margin) < 1e-4 * max(1.0, abs(fa.margin))
        direction = np.array([0, 0, 1.0, 0, 0, 0])
        ca = clarabel.capacity(CapacityProblem(grasp, box, direction, F))
        cb = scs.capacity(CapacityProblem(grasp, box, direction, F))
        assert rel(cb.capacity, ca.capacity) < 1e-4


def test_missing_solver_names_the_pip_package() -> None:
    missing = [s for s in ("MOSEK", "GUROBI", "COPT", "XPRESS") if s not in cp.installed_solvers()]
    if not missing:
        pytest.skip("every commercial solver is installed")
    with pytest.raises(SolverNotAvailableError, match="pip install"):
        CvxpySolver(solver=missing[0])
    with pytest.raises(SolverNotAvailableError, match="pip install"):
        get_solver("cvxpy", solver=missing[0].lower())
    with pytest.raises(InvalidInputError, match="form"):
        CvxpySolver(form="sdp")


def test_registry_builds_the_backend() -> None:
    solver = get_solver("cvxpy", form="soc", tol=1e-9)
    assert isinstance(solver, CvxpySolver) and solver.name == "cvxpy" and solver.form == "soc"
    assert solver._options == {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9}
    assert CvxpySolver(solver="SCS", tol=1e-7)._options == {"eps_abs": 1e-7, "eps_rel": 1e-7}


# ---------------------------------------------------------------------------------------------
# The parametrized (DPP) MAXDET


@pytest.mark.parametrize("form", ["lmi", "soc"])
def test_parametrized_maxdet_matches_fresh_solves(form: str) -> None:
    rng = np.random.default_rng(5)
    grasp = random_grasp(rng, 4)
    template = OptimizationProblem(grasp, Bounds(-4.0, 4.0), np.zeros(6))
    reusable = ParametrizedMaxdet(template, form=form)
    assert reusable.problem.is_dcp(dpp=True) and reusable.n_rows == 2 * grasp.m
    fresh = FORMS[form]
    for i in range(3):
        F = grasp.G @ random_interior_force(rng, grasp)
        bounds = Bounds(-4.0, 4.0) if i < 2 else Bounds(-3.0, 3.5)
        a = reusable.solve(F, bounds if i == 2 else None)
        b = fresh.optimization(OptimizationProblem(grasp, bounds, F))
        assert a.status == b.status == "optimal"
        assert rel(a.objective, b.objective) < 1e-6
        assert a.check().ok(1e-7, scale=4.0)
        # the raw-array entry point gives the same
        status, x, objective, _ = reusable.solve_arrays(F, bounds.inequalities(grasp.m)[1])
        assert status == "optimal" and rel(objective, b.objective) < 1e-6
    with pytest.raises(InvalidInputError):
        reusable.solve(np.zeros(6), Bounds(jacobian=np.eye(grasp.m), effort_upper=np.ones(grasp.m)))


# ---------------------------------------------------------------------------------------------
# Against the native solver (docs/solvers.md: native and cvxpy agree to about 1e-6 on the objective)


@pytest.mark.parametrize("seed", [1, 3, 8, 9])
def test_agrees_with_the_native_solver(seed: int) -> None:
    native = get_solver("native")
    rng = np.random.default_rng(seed)
    grasp = random_grasp(rng, 2 + seed % 5)
    F = grasp.G @ random_interior_force(rng, grasp)
    box = Bounds(-4.0, 4.0)
    problem = OptimizationProblem(grasp, box, F)
    a, b = native.optimization(problem), SOC.optimization(problem)
    assert a.status == b.status == "optimal"
    assert rel(b.objective, a.objective) < 1e-6
    assert np.allclose(a.force, b.force, atol=1e-4 * max(1.0, np.abs(a.force).max()))
    closure = ForceClosureProblem(grasp)
    assert abs(native.force_closure(closure).margin - LMI.force_closure(closure).margin) < 1e-6
    existence = ExistenceProblem(grasp, box, 3 * F)
    assert abs(native.existence(existence).margin - LMI.existence(existence).margin) < 1e-6
    direction = np.random.default_rng(1000 + seed).normal(size=6)
    ca = native.capacity(CapacityProblem(grasp, box, direction))
    cb = SOC.capacity(CapacityProblem(grasp, box, direction))
    assert ca.status == cb.status == "optimal" and cb.capacity > 0.1
    assert rel(cb.capacity, ca.capacity) < 1e-6
