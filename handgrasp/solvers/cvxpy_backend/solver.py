"""``CvxpySolver``: the grasp problems as cvxpy conic programs (see the package docstring)."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import cvxpy as cp
import numpy as np

from ...core.exceptions import InvalidInputError
from ...core.problems import (
    CapacityProblem,
    ExistenceProblem,
    ForceClosureProblem,
    OptimizationProblem,
)
from ...core.results import (
    INFEASIBLE,
    NO_INTERIOR,
    SOLVER_ERROR,
    UNBOUNDED,
    CapacityResult,
    Certificate,
    ExistenceResult,
    ForceClosureResult,
    OptimizationResult,
)
from .formulation import (
    FORMS,
    STATUS,
    TIGHT_TOL,
    Constraints,
    CvxpyModel,
    certificate_problem,
    check_solver_installed,
    cone_constraints,
    expression_value,
    join_messages,
    log_det_expression,
    log_det_value,
    normalized_certificate,
    quiet,
    tolerance_options,
)

_EMPTY = CvxpyModel(cp.Problem(cp.Minimize(0)), cp.Variable(1))  # stands in for a failed build

if TYPE_CHECKING:
    from .parametrized import ParametrizedMaxdet


@dataclass
class _Outcome:
    status: str  # handgrasp status word
    cvxpy_status: str
    iterations: int
    seconds: float
    message: str = ""

    @property
    def has_solution(self) -> bool:
        return self.cvxpy_status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)


class CvxpySolver:
    """Grasp problems as cvxpy conic programs.

    solver: a cvxpy solver name (``"CLARABEL"``, ``"SCS"``, any of ``cp.installed_solvers()``)
    form: ``"lmi"`` (PSD blocks, ``cp.log_det``: the paper's form) or ``"soc"`` (arrow pieces as
        second-order cones, closed-form log dets)
    tol: the solver's tolerances (Clarabel ``tol_gap_abs``, ``tol_gap_rel``, ``tol_feas``; SCS
        ``eps_abs``, ``eps_rel``); None keeps the solver's defaults
    verbose: let the solver print its log
    margin_tol: tolerance on the margins: force closure iff ``t* > margin_tol``; a wrench is
        feasible iff ``t* >= -margin_tol * max(1, |F|_inf)``
    constraints: optional ``f(x) -> [cvxpy constraints]`` added to every problem
    solver_options: further keyword arguments for ``cp.Problem.solve``
    """

    name = "cvxpy"

    def __init__(
        self,
        solver: str = "CLARABEL",
        form: str = "lmi",
        tol: float | None = None,
        verbose: bool = False,
        margin_tol: float = 1e-8,
        constraints: Constraints | None = None,
        solver_options: Mapping[str, Any] | None = None,
    ) -> None:
        self.solver = check_solver_installed(solver)
        if form not in FORMS:
            raise InvalidInputError("form", form, f"choose one of {', '.join(FORMS)}")
        self.form = form
        self.tol = tol
        self.verbose = bool(verbose)
        if not np.isfinite(margin_tol) or margin_tol < 0:
            raise InvalidInputError("margin_tol", margin_tol, "must be a finite number >= 0")
        self.margin_tol = float(margin_tol)
        if constraints is not None and not callable(constraints):
            raise InvalidInputError("constraints", constraints, "must be a callable f(x) -> list")
        self.constraints = constraints
        self.solver_options = dict(solver_options or {})
        self._options = {**tolerance_options(self.solver, tol), **self.solver_options}

    def __repr__(self) -> str:
        return f"CvxpySolver(solver={self.solver!r}, form={self.form!r}, tol={self.tol!r})"

    # -- building -----------------------------------------------------------------------------

    def _extra(self, x: cp.Variable) -> list[cp.Constraint]:
        return [] if self.constraints is None else list(self.constraints(x))

    def build_force_closure(self, problem: ForceClosureProblem) -> CvxpyModel:
        """``max t`` s.t. ``G x = 0``, ``P(x) >= t I``, sum of normal components ``= 1``."""
        grasp = problem.grasp
        x, t = cp.Variable(grasp.m, name="x"), cp.Variable(name="t")
        eq = grasp.G @ x == 0
        extra = self._extra(x)
        constraints = [
            eq,
            cp.sum(x[grasp.normal_index]) == 1,
            *cone_constraints(grasp, x, self.form, t),
        ]
        return CvxpyModel(cp.Problem(cp.Maximize(t), constraints + extra), x, t, eq, None, extra)

    def build_existence(self, problem: ExistenceProblem) -> CvxpyModel:
        """``max t`` s.t. ``G x = F``, ``P(x) >= t I``, ``A x + t <= b``, ``t <= 1``."""
        grasp = problem.grasp
        A, b, _ = problem.inequalities
        x, t = cp.Variable(grasp.m, name="x"), cp.Variable(name="t")
        eq = grasp.G @ x == problem.wrench
        constraints = [eq, t <= 1, *cone_constraints(grasp, x, self.form, t)]
        bnd = None
        if A.shape[0]:
            bnd = A @ x + t <= b
            constraints.append(bnd)
        extra = self._extra(x)
        return CvxpyModel(cp.Problem(cp.Maximize(t), constraints + extra), x, t, eq, bnd, extra)

    def build_optimization(self, problem: OptimizationProblem) -> CvxpyModel:
        """``min w^T x - ln det P(x)`` (maxdet) or ``min w^T x``, ``P(x) >= 0`` (linear),
        s.t. ``G x = F`` and ``A x <= b``."""
        grasp = problem.grasp
        A, b, _ = problem.inequalities
        x = cp.Variable(grasp.m, name="x")
        w = problem.weight_vector
        eq = grasp.G @ x == problem.wrench
        constraints: list[cp.Constraint] = [eq]
        if problem.objective == "maxdet":
            objective = cp.Minimize(w @ x - log_det_expression(grasp, x, self.form))
        else:
            objective = cp.Minimize(w @ x)
            constraints += cone_constraints(grasp, x, self.form)
        bnd = None
        if A.shape[0]:
            bnd = A @ x <= b
            constraints.append(bnd)
        extra = self._extra(x)
        return CvxpyModel(cp.Problem(objective, constraints + extra), x, None, eq, bnd, extra)

    def build_capacity(self, problem: CapacityProblem) -> CvxpyModel:
        """``max s`` s.t. ``G x = F0 + s d``, ``P(x) >= 0``, ``A x <= b``."""
        grasp = problem.grasp
        A, b, _ = problem.inequalities
        x, s = cp.Variable(grasp.m, name="x"), cp.Variable(name="s")
        eq = grasp.G @ x - s * problem.direction == problem.base_wrench
        constraints = [eq, *cone_constraints(grasp, x, self.form)]
        bnd = None
        if A.shape[0]:
            bnd = A @ x <= b
            constraints.append(bnd)
        extra = self._extra(x)
        return CvxpyModel(cp.Problem(cp.Maximize(s), constraints + extra), x, s, eq, bnd, extra)

    # -- solving ------------------------------------------------------------------------------

    def _run(self, model: CvxpyModel | Callable[[], CvxpyModel], started: float) -> tuple[CvxpyModel, _Outcome]:
        """Build (when given a builder) and solve; every exception becomes ``solver_error``."""
        try:
            if callable(model):
                model = model()
            with quiet():
                model.problem.solve(solver=self.solver, verbose=self.verbose, **self._options)
        except Exception as err:  # cvxpy.error.SolverError, DCPError, a failed factorization...
            failed = _Outcome(
                SOLVER_ERROR,
                cp.SOLVER_ERROR,
                0,
                time.perf_counter() - started,
                f"{self.solver} failed: {type(err).__name__}: {err}",
            )
            return (model if isinstance(model, CvxpyModel) else _EMPTY), failed
        cvx_status = model.problem.status or cp.SOLVER_ERROR
        status = STATUS.get(cvx_status, SOLVER_ERROR)
        stats = model.problem.solver_stats
        iterations = int(stats.num_iters) if stats is not None and stats.num_iters is not None else 0
        message = "" if cvx_status == cp.OPTIMAL else f"cvxpy/{self.solver} status {cvx_status!r}"
        return model, _Outcome(status, cvx_status, iterations, time.perf_counter() - started, message)

    def force_closure(self, problem: ForceClosureProblem) -> ForceClosureResult:
        """Force closure (Sec. 4.1): ``rank G = 6`` and margin ``t* > 0``."""
        started = time.perf_counter()
        rank = problem.grasp.rank
        model, out = self._run(lambda: self.build_force_closure(problem), started)
        margin, force, closure = -np.inf, None, False
        message = out.message
        if out.has_solution and model.x.value is not None:
            margin = expression_value(model.scalar)
            force = np.array(model.x.value, dtype=float)
            closure = rank == 6 and margin > self.margin_tol
            if rank < 6:
                message = join_messages(message, f"rank(G) = {rank} < 6: no force closure whatever the margin")
        elif out.status == INFEASIBLE:
            message = join_messages(message, "no x with G x = 0 and a positive sum of normal components")
        return ForceClosureResult(
            status=out.status,
            solver=self.name,
            iterations=out.iterations,
            solve_time=out.seconds,
            problem=problem,
            has_force_closure=closure,
            rank=rank,
            margin=margin,
            internal_force=force,
            message=message,
        )

    def existence(self, problem: ExistenceProblem) -> ExistenceResult:
        """Force existence (Sec. 4.2): margin ``t*``; a "no" comes with a verified certificate."""
        started = time.perf_counter()
        grasp, F = problem.grasp, problem.wrench
        A, b, _ = problem.inequalities
        residual = grasp.wrench_residual(F)
        norm_r = float(np.linalg.norm(residual))
        if not grasp.in_range(F):
            cert: Certificate | None = Certificate(y=grasp.separating_wrench(F), nu=np.zeros(A.shape[0]))
            message = f"the wrench is not in range(G) (rank {grasp.rank}); residual {norm_r:.3g}"
            if not cert.verify(grasp, F, problem.bounds):
                message = join_messages(message, "the range certificate did not verify")
                cert = None
            return ExistenceResult(
                status=INFEASIBLE,
                solver=self.name,
                iterations=0,
                solve_time=time.perf_counter() - started,
                problem=problem,
                feasible=False,
                margin=-np.inf,
                force=None,
                certificate=cert,
                message=message,
            )
        model, out = self._run(lambda: self.build_existence(problem), started)
        if not out.has_solution or model.x.value is None:
            return ExistenceResult(
                status=out.status,
                solver=self.name,
                iterations=out.iterations,
                solve_time=out.seconds,
                problem=problem,
                feasible=False,
                margin=np.nan,
                force=None,
                certificate=None,
                message=join_messages(out.message, "the margin problem was not solved"),
            )
        margin = expression_value(model.scalar)
        if margin >= -self._feasibility_tol(F):
            return ExistenceResult(
                status=out.status,
                solver=self.name,
                iterations=out.iterations,
                solve_time=out.seconds,
                problem=problem,
                feasible=True,
                margin=margin,
                force=np.array(model.x.value, dtype=float),
                certificate=None,
                message=out.message,
            )
        cert, why = self._certificate(model, problem)
        message = join_messages(out.message, why)
        return ExistenceResult(
            status=INFEASIBLE,
            solver=self.name,
            iterations=out.iterations,
            solve_time=time.perf_counter() - started,
            problem=problem,
            feasible=False,
            margin=margin,
            force=None,
            certificate=cert,
            message=message,
        )

    def _certificate(self, model: CvxpyModel, problem: ExistenceProblem) -> tuple[Certificate | None, str]:
        """A verified ``(y, nu)``, normalized to norm 1, or None and why.

        1. The duals of the margin problem. cvxpy's multiplier ``y_c`` of ``G x == F`` enters its
           Lagrangian as ``+y_c.(G x - F)``, so stationarity reads ``G^T y_c + A^T nu`` in ``K*``:
           the certificate is ``y = -y_c`` and ``nu`` the multipliers of ``A x + t <= b``; its gap
           ``y.F - nu.b`` is ``-t*`` (strong duality, ``t <= 1`` inactive). Its ``s`` is in ``K*``
           only up to the solver's stationarity residual, and often on the boundary of ``K*``.
        2. If that does not verify, the most interior certificate (``certificate_problem``), at
           the solver's tolerance, then at a tight one.
        """
        if model.extra:
            return None, "no certificate: user constraints are not part of (y, nu)"
        assert model.equilibrium is not None
        grasp, F, bounds = problem.grasp, problem.wrench, problem.bounds

        def margin_duals() -> tuple[np.ndarray | None, np.ndarray | None]:
            n_rows = problem.inequalities[0].shape[0]
            y_c = model.equilibrium.dual_value  # type: ignore[union-attr]
            nu_c = None if model.bounds is None else model.bounds.dual_value
            if y_c is None or (model.bounds is not None and nu_c is None):
                return None, None
            nu = np.zeros(n_rows) if nu_c is None else np.maximum(np.asarray(nu_c, dtype=float).reshape(n_rows), 0.0)
            return 0.0 - np.asarray(y_c, dtype=float).reshape(6), nu

        tried: list[str] = []
        for source, candidate in (
            ("duals of the margin problem", margin_duals),
            ("most interior certificate", lambda: self._interior_certificate(problem, tight=False)),
            (
                "most interior certificate at a tight tol",
                lambda: self._interior_certificate(problem, tight=True),
            ),
        ):
            cert = normalized_certificate(*candidate())
            if cert is None:
                tried.append(f"{source}: not found")
                continue
            if cert.verify(grasp, F, bounds):
                return cert, ""
            e = cert.evidence(grasp, F, bounds)
            worst = min(e["dual_cone_margins"])
            tried.append(f"{source}: gap {e['gap']:.3g}, min dual-cone margin {worst:.3g}")
        return None, "no certificate verified (" + "; ".join(tried) + ")"

    def _interior_certificate(
        self, problem: ExistenceProblem, tight: bool
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        cert_problem, y, nu = certificate_problem(problem)
        options = dict(self._options)
        if tight:
            try:
                options.update(tolerance_options(self.solver, TIGHT_TOL.get(self.solver, 1e-10)))
            except InvalidInputError:  # no tolerance mapping for this solver
                return None, None
        try:
            with quiet():
                cert_problem.solve(solver=self.solver, verbose=self.verbose, **options)
        except Exception:
            return None, None
        if cert_problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or y.value is None:
            return None, None
        n_rows = problem.inequalities[0].shape[0]
        nu_value = (
            np.zeros(n_rows) if nu is None else np.maximum(np.asarray(nu.value, dtype=float).reshape(n_rows), 0.0)
        )
        return np.asarray(y.value, dtype=float).reshape(6), nu_value

    def optimization(self, problem: OptimizationProblem) -> OptimizationResult:
        """Force optimization (Sec. 4.3): MAXDET, or the linear objective over the closed cones.

        MAXDET is unbounded below exactly when the problem is feasible and some ``dx != 0`` in the
        cones has ``G dx = 0``, ``A dx <= 0`` and ``w.dx = 0`` (possible only where a weight
        ``d_i`` is 0). Interior-point solvers rarely detect that on exponential cones, so it is
        checked first, with an SOCP. A failed solve is diagnosed with the cone margin ``max t``
        s.t. ``G x = F``, ``A x <= b``, ``P(x) >= t I``: ``infeasible`` or ``no_interior``.
        """
        started = time.perf_counter()
        grasp, w = problem.grasp, problem.weight_vector
        assert problem.weights is not None
        if problem.objective == "maxdet" and self.constraints is None and np.any(problem.weights == 0):
            dx = self._recession_direction(problem)
            if dx is not None:
                t_star, _ = self._interior_margin(problem)
                if np.isfinite(t_star) and t_star >= -self._feasibility_tol(problem.wrench):
                    return OptimizationResult(
                        status=UNBOUNDED,
                        solver=self.name,
                        iterations=0,
                        solve_time=time.perf_counter() - started,
                        problem=problem,
                        objective=-np.inf,
                        force=None,
                        history=None,
                        message="unbounded below: an internal force with zero weight can grow without "
                        f"limit (normal components {np.round(dx[grasp.normal_index], 6).tolist()})",
                    )
        model, out = self._run(lambda: self.build_optimization(problem), started)
        if out.status == UNBOUNDED:
            return OptimizationResult(
                status=UNBOUNDED,
                solver=self.name,
                iterations=out.iterations,
                solve_time=out.seconds,
                problem=problem,
                objective=-np.inf,
                force=None,
                history=None,
                message=join_messages(out.message, "the objective is unbounded below"),
            )
        if out.has_solution and model.x.value is not None:
            x = np.array(model.x.value, dtype=float)
            if problem.objective == "maxdet":
                objective = float(w @ x) - log_det_value(grasp, x)
            else:
                objective = float(w @ x)
            if np.isfinite(objective):
                return OptimizationResult(
                    status=out.status,
                    solver=self.name,
                    iterations=out.iterations,
                    solve_time=out.seconds,
                    problem=problem,
                    objective=objective,
                    force=x,
                    history=None,
                    message=out.message,
                )
            out.message = join_messages(out.message, "the returned force is on the boundary of the cones")
        status, message = out.status, out.message
        t_star, why = self._interior_margin(problem)
        if t_star < -self._feasibility_tol(problem.wrench):
            status = INFEASIBLE
            message = join_messages(message, why or f"no feasible force (cone margin {t_star:.3g})")
        elif problem.objective == "maxdet" and t_star <= self._interior_tol(problem):
            status = NO_INTERIOR
            message = join_messages(message, f"feasible, but no force strictly inside the cones (margin {t_star:.3g})")
        return OptimizationResult(
            status=status,
            solver=self.name,
            iterations=out.iterations,
            solve_time=time.perf_counter() - started,
            problem=problem,
            objective=np.inf if status == INFEASIBLE else np.nan,
            force=None,
            history=None,
            message=message,
        )

    def _feasibility_tol(self, wrench: np.ndarray) -> float:
        return self.margin_tol * max(1.0, float(np.max(np.abs(wrench))))

    def _interior_tol(self, problem: OptimizationProblem) -> float:
        return max(1e-6, 100 * self.margin_tol) * max(1.0, float(np.max(np.abs(problem.wrench))))

    def _interior_margin(self, problem: OptimizationProblem) -> tuple[float, str]:
        """``max t`` s.t. ``G x = F``, ``A x <= b`` (hard), ``P(x) >= t I``, ``t <= 1``.

        ``-inf`` when even that is infeasible (F outside range(G), or the bounds cannot be met).
        """
        grasp = problem.grasp
        if not grasp.in_range(problem.wrench):
            return -np.inf, "the wrench is not in range(G)"
        A, b, _ = problem.inequalities
        x, t = cp.Variable(grasp.m), cp.Variable()
        constraints = [
            grasp.G @ x == problem.wrench,
            t <= 1,
            *cone_constraints(grasp, x, self.form, t),
        ]
        if A.shape[0]:
            constraints.append(A @ x <= b)
        model, out = self._run(
            lambda: CvxpyModel(cp.Problem(cp.Maximize(t), constraints + self._extra(x)), x, t),
            time.perf_counter(),
        )
        if out.has_solution:
            return expression_value(t), ""
        if out.status == INFEASIBLE:
            return -np.inf, "no force satisfies G x = F and the bounds"
        return np.nan, f"the cone margin was not found ({out.message})"

    def _recession_direction(self, problem: OptimizationProblem) -> np.ndarray | None:
        """A ``dx`` in the cones with ``G dx = 0``, ``A dx <= 0``, ``w.dx = 0``, normals summing
        to 1, or None when there is none (then MAXDET is bounded below)."""
        grasp = problem.grasp
        A, _, _ = problem.inequalities
        dx = cp.Variable(grasp.m)
        normals = cp.sum(dx[grasp.normal_index])
        constraints = [
            grasp.G @ dx == 0,
            problem.weight_vector @ dx == 0,
            normals <= 1,
            *cone_constraints(grasp, dx, "soc"),
        ]
        if A.shape[0]:
            constraints.append(A @ dx <= 0)
        _, out = self._run(CvxpyModel(cp.Problem(cp.Maximize(normals), constraints), dx), time.perf_counter())
        if out.has_solution and dx.value is not None and expression_value(normals) > 0.5:
            return np.array(dx.value, dtype=float)
        return None

    def capacity(self, problem: CapacityProblem) -> CapacityResult:
        """Wrench capacity: ``max s`` s.t. ``G x = F0 + s d``, cones, bounds."""
        started = time.perf_counter()
        model, out = self._run(lambda: self.build_capacity(problem), started)
        if out.has_solution and model.x.value is not None:
            return CapacityResult(
                status=out.status,
                solver=self.name,
                iterations=out.iterations,
                solve_time=out.seconds,
                problem=problem,
                capacity=expression_value(model.scalar),
                force=np.array(model.x.value, dtype=float),
                message=out.message,
            )
        if out.status == UNBOUNDED:
            return CapacityResult(
                status=UNBOUNDED,
                solver=self.name,
                iterations=out.iterations,
                solve_time=out.seconds,
                problem=problem,
                capacity=np.inf,
                force=None,
                message=join_messages(out.message, "every multiple of the direction is feasible"),
            )
        capacity = -np.inf if out.status == INFEASIBLE else np.nan
        message = out.message
        if out.status == INFEASIBLE:
            message = join_messages(message, "no multiple of the direction added to the base wrench is feasible")
        return CapacityResult(
            status=out.status,
            solver=self.name,
            iterations=out.iterations,
            solve_time=out.seconds,
            problem=problem,
            capacity=capacity,
            force=None,
            message=message,
        )

    def parametrized_maxdet(self, problem: OptimizationProblem) -> ParametrizedMaxdet:
        """A reusable MAXDET problem with this backend's settings (see ``ParametrizedMaxdet``)."""
        from .parametrized import ParametrizedMaxdet

        return ParametrizedMaxdet(
            problem,
            solver=self.solver,
            form=self.form,
            tol=self.tol,
            verbose=self.verbose,
            solver_options=self.solver_options,
        )
