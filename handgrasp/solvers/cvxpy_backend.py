"""The ``cvxpy`` backend: the reference solver, on Clarabel by default (SCS, MOSEK if installed).

Two equivalent formulations of the friction cones (docs/concepts.md, "Contact models and their cones"):

- ``form="lmi"``, the paper's form: one PSD constraint per contact block
  ``P_i(x) = sum_j x_ij S_ij`` (``handgrasp.core.cones.cone_basis_matrices``) and ``cp.log_det``
  of each block for the MAXDET barrier;
- ``form="soc"``: every arrow block ``[[s I, u], [u^T, s]]`` of ``handgrasp.core.cones.arrow_pieces``
  as ``cp.SOC(s, u)``, and its log determinant in closed form,
  ``ln det = (q - 1) ln s + ln(s - |u|^2 / s)`` (``ln s`` for a 1 x 1 piece), written in DCP.

A margin ``P(x) >= t I`` is written blockwise in the LMI form and as ``s_j - t >= |u_j|`` in the
SOC form: the smallest eigenvalue of an arrow block is ``s - |u|`` (or ``s`` when ``q = 1``).

Users can add constraints of their own: ``CvxpySolver(constraints=lambda x: [x[2] <= 5])``
appends them (on the stacked contact wrench ``x``, a ``cp.Variable(m)``) to every problem.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import cvxpy as cp
import cvxpy.settings as cps
import numpy as np

from ..core.cones import arrow_pieces, cone_basis_matrices, log_det_block
from ..core.exceptions import InvalidInputError, SolverNotAvailableError
from ..core.grasp import Grasp
from ..core.problems import (
    Bounds,
    CapacityProblem,
    ExistenceProblem,
    ForceClosureProblem,
    OptimizationProblem,
)
from ..core.results import (
    INACCURATE,
    INFEASIBLE,
    MAX_ITERATIONS,
    NO_INTERIOR,
    OPTIMAL,
    SOLVER_ERROR,
    UNBOUNDED,
    CapacityResult,
    Certificate,
    ExistenceResult,
    ForceClosureResult,
    OptimizationResult,
)

__all__ = [
    "PIP_NAMES",
    "CvxpyModel",
    "CvxpySolver",
    "ParametrizedMaxdet",
    "certificate_problem",
    "check_solver_installed",
    "cone_constraints",
    "dual_cone_constraints",
    "log_det_expression",
    "log_det_value",
]

FORMS = ("lmi", "soc")

#: cvxpy solver name -> the pip package that provides it.
PIP_NAMES: dict[str, str] = {
    "CLARABEL": "clarabel",
    "SCS": "scs",
    "MOSEK": "mosek",
    "ECOS": "ecos",
    "ECOS_BB": "ecos",
    "CVXOPT": "cvxopt",
    "SDPA": "sdpa-python",
    "COPT": "coptpy",
    "GUROBI": "gurobipy",
    "XPRESS": "xpress",
    "CPLEX": "cplex",
    "SCIP": "pyscipopt",
    "PIQP": "piqp",
    "QOCO": "qoco",
    "CUCLARABEL": "cuclarabel",
}

#: cvxpy status -> handgrasp status word (``results.py``).
_STATUS: dict[str, str] = {
    cp.OPTIMAL: OPTIMAL,
    cp.OPTIMAL_INACCURATE: INACCURATE,
    cp.INFEASIBLE: INFEASIBLE,
    cp.INFEASIBLE_INACCURATE: INACCURATE,
    cp.UNBOUNDED: UNBOUNDED,
    cp.UNBOUNDED_INACCURATE: INACCURATE,
    cps.INFEASIBLE_OR_UNBOUNDED: SOLVER_ERROR,
    cp.USER_LIMIT: MAX_ITERATIONS,
    cp.SOLVER_ERROR: SOLVER_ERROR,
}

#: Tolerances for the last try at a certificate that verifies.
TIGHT_TOL: dict[str, float] = {"CLARABEL": 1e-11, "SCS": 1e-10, "ECOS": 1e-10, "MOSEK": 1e-11}

#: Relative size of ``F``'s component outside range(G) above which ``F`` is unreachable.
RANGE_RTOL = 1e-9

Constraints = Callable[[cp.Variable], Sequence[cp.Constraint]]


def _tolerance_options(solver: str, tol: float | None) -> dict[str, Any]:
    if tol is None:
        return {}
    tol = float(tol)
    if not np.isfinite(tol) or tol <= 0.0:
        raise InvalidInputError("tol", tol, "must be a finite number > 0")
    if solver in ("CLARABEL", "CUCLARABEL"):
        return {"tol_gap_abs": tol, "tol_gap_rel": tol, "tol_feas": tol}
    if solver == "SCS":
        return {"eps_abs": tol, "eps_rel": tol}
    if solver in ("ECOS", "ECOS_BB"):
        return {"abstol": tol, "reltol": tol, "feastol": tol}
    if solver == "MOSEK":
        return {
            "mosek_params": {
                "MSK_DPAR_INTPNT_CO_TOL_PFEAS": tol,
                "MSK_DPAR_INTPNT_CO_TOL_DFEAS": tol,
                "MSK_DPAR_INTPNT_CO_TOL_REL_GAP": tol,
            }
        }
    raise InvalidInputError("tol", tol, f"no tolerance mapping for solver {solver}; pass solver_options instead")


def check_solver_installed(solver: str) -> str:
    """The upper-case cvxpy name of ``solver``; raise if cvxpy cannot find it."""
    if not isinstance(solver, str):
        raise InvalidInputError("solver", solver, "must be a cvxpy solver name, e.g. 'CLARABEL'")
    name = solver.upper()
    installed = cp.installed_solvers()
    if name not in installed:
        package = PIP_NAMES.get(name, name.lower())
        raise SolverNotAvailableError(
            f"cvxpy solver {name!r} is not installed: pip install {package} (installed: {', '.join(installed)})"
        )
    return name


# ---------------------------------------------------------------------------------------------
# Building blocks: cones, margins and barriers on the stacked contact wrench x.


def cone_constraints(
    grasp: Grasp, x: cp.Expression, form: str = "lmi", t: cp.Expression | None = None
) -> list[cp.Constraint]:
    """``P(x) >= t I`` (``P(x) >= 0`` when ``t`` is None), blockwise, in the chosen form."""
    out: list[cp.Constraint] = []
    for contact, start in zip(grasp.contacts, grasp.offsets[:-1], strict=True):
        xi = x[int(start) : int(start) + contact.dim]
        if form == "lmi":
            S = cone_basis_matrices(contact)
            q = S.shape[1]
            block = _lmi_expression(S, xi)
            out.append(block >> (0 if t is None else t * np.eye(q)))
            continue
        for piece in arrow_pieces(contact):
            s = piece.c @ xi
            if t is not None:
                s = s - t
            if piece.q == 1:
                out.append(s >= 0)
            else:
                out.append(cp.SOC(s, piece.D @ xi))
    return out


def _lmi_expression(S: np.ndarray, xi: cp.Expression) -> cp.Expression:
    """``sum_j xi_j S_j`` as one affine expression (one matrix product, not a sum of terms)."""
    m_i, q, _ = S.shape
    flat = S.reshape(m_i, q * q).T  # (q*q, m_i); S_j symmetric, so the order is immaterial
    return cp.reshape(flat @ xi, (q, q), order="C")


def log_det_expression(grasp: Grasp, x: cp.Expression, form: str = "lmi") -> cp.Expression:
    """``ln det P(x)`` as a concave cvxpy expression (``cp.log_det`` or the closed forms)."""
    terms: list[cp.Expression] = []
    for contact, start in zip(grasp.contacts, grasp.offsets[:-1], strict=True):
        xi = x[int(start) : int(start) + contact.dim]
        if form == "lmi":
            terms.append(cp.log_det(_lmi_expression(cone_basis_matrices(contact), xi)))
            continue
        for piece in arrow_pieces(contact):
            s = piece.c @ xi
            if piece.q == 1:
                terms.append(cp.log(s))
                continue
            # ln det = (q - 1) ln s + ln(s - |u|^2/s); the reshape works around cvxpy 1.9.3
            # failing to canonicalize log(s - quad_over_lin(u, s)) (docs/solvers.md).
            inner = s - cp.quad_over_lin(piece.D @ xi, s)
            terms.append((piece.q - 1) * cp.log(s) + cp.log(cp.reshape(inner, (), order="F")))
    return cp.sum(cp.hstack(terms))


def log_det_value(grasp: Grasp, x: np.ndarray) -> float:
    """``ln det P(x)`` from the closed forms (``-inf`` outside the open cones)."""
    pairs = zip(grasp.contacts, grasp.split(x), strict=True)
    return float(sum(log_det_block(c, xi) for c, xi in pairs))


# ---------------------------------------------------------------------------------------------


@dataclass
class CvxpyModel:
    """A built cvxpy problem and the handles the backend reads back.

    problem: the ``cp.Problem``; x: the stacked contact wrench ``cp.Variable(m)``;
    scalar: the margin ``t`` or capacity ``s`` variable (None for optimization);
    equilibrium: the constraint ``G x == F``; bounds: the constraint on ``A x <= b`` (or None);
    extra: the user constraints that were appended.
    """

    problem: cp.Problem
    x: cp.Variable
    scalar: cp.Variable | None = None
    equilibrium: cp.Constraint | None = None
    bounds: cp.Constraint | None = None
    extra: list[cp.Constraint] = field(default_factory=list)


_EMPTY = CvxpyModel(cp.Problem(cp.Minimize(0)), cp.Variable(1))  # stands in for a failed build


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
        self._options = {**_tolerance_options(self.solver, tol), **self.solver_options}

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
            with _quiet():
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
        status = _STATUS.get(cvx_status, SOLVER_ERROR)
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
            margin = _value(model.scalar)
            force = np.array(model.x.value, dtype=float)
            closure = rank == 6 and margin > self.margin_tol
            if rank < 6:
                message = _join(message, f"rank(G) = {rank} < 6: no force closure whatever the margin")
        elif out.status == INFEASIBLE:
            message = _join(message, "no x with G x = 0 and a positive sum of normal components")
        return ForceClosureResult(
            out.status,
            self.name,
            out.iterations,
            out.seconds,
            problem,
            closure,
            rank,
            margin,
            force,
            message,
        )

    def existence(self, problem: ExistenceProblem) -> ExistenceResult:
        """Force existence (Sec. 4.2): margin ``t*``; a "no" comes with a verified certificate."""
        started = time.perf_counter()
        grasp, F = problem.grasp, problem.wrench
        A, b, _ = problem.inequalities
        residual = grasp.wrench_residual(F)
        norm_r = float(np.linalg.norm(residual))
        if norm_r > RANGE_RTOL * max(float(np.linalg.norm(F)), 1e-300):
            cert: Certificate | None = Certificate(grasp.separating_wrench(F), np.zeros(A.shape[0]))
            message = f"the wrench is not in range(G) (rank {grasp.rank}); residual {norm_r:.3g}"
            if not cert.verify(grasp, F, problem.bounds):
                message = _join(message, "the range certificate did not verify")
                cert = None
            return ExistenceResult(
                INFEASIBLE,
                self.name,
                0,
                time.perf_counter() - started,
                problem,
                False,
                -np.inf,
                None,
                cert,
                message,
            )
        model, out = self._run(lambda: self.build_existence(problem), started)
        if not out.has_solution or model.x.value is None:
            return ExistenceResult(
                out.status,
                self.name,
                out.iterations,
                out.seconds,
                problem,
                False,
                np.nan,
                None,
                None,
                _join(out.message, "the margin problem was not solved"),
            )
        margin = _value(model.scalar)
        if margin >= -self._feasibility_tol(F):
            return ExistenceResult(
                out.status,
                self.name,
                out.iterations,
                out.seconds,
                problem,
                True,
                margin,
                np.array(model.x.value, dtype=float),
                None,
                out.message,
            )
        cert, why = self._certificate(model, problem)
        message = _join(out.message, why)
        return ExistenceResult(
            INFEASIBLE,
            self.name,
            out.iterations,
            time.perf_counter() - started,
            problem,
            False,
            margin,
            None,
            cert,
            message,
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
            cert = _normalized(*candidate())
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
                options.update(_tolerance_options(self.solver, TIGHT_TOL.get(self.solver, 1e-10)))
            except InvalidInputError:  # no tolerance mapping for this solver
                return None, None
        try:
            with _quiet():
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
                        UNBOUNDED,
                        self.name,
                        0,
                        time.perf_counter() - started,
                        problem,
                        -np.inf,
                        None,
                        None,
                        "unbounded below: an internal force with zero weight can grow without "
                        f"limit (normal components {np.round(dx[grasp.normal_index], 6).tolist()})",
                    )
        model, out = self._run(lambda: self.build_optimization(problem), started)
        if out.status == UNBOUNDED:
            return OptimizationResult(
                UNBOUNDED,
                self.name,
                out.iterations,
                out.seconds,
                problem,
                -np.inf,
                None,
                None,
                _join(out.message, "the objective is unbounded below"),
            )
        if out.has_solution and model.x.value is not None:
            x = np.array(model.x.value, dtype=float)
            if problem.objective == "maxdet":
                objective = float(w @ x) - log_det_value(grasp, x)
            else:
                objective = float(w @ x)
            if np.isfinite(objective):
                return OptimizationResult(
                    out.status,
                    self.name,
                    out.iterations,
                    out.seconds,
                    problem,
                    objective,
                    x,
                    None,
                    out.message,
                )
            out.message = _join(out.message, "the returned force is on the boundary of the cones")
        status, message = out.status, out.message
        t_star, why = self._interior_margin(problem)
        if t_star < -self._feasibility_tol(problem.wrench):
            status = INFEASIBLE
            message = _join(message, why or f"no feasible force (cone margin {t_star:.3g})")
        elif problem.objective == "maxdet" and t_star <= self._interior_tol(problem):
            status = NO_INTERIOR
            message = _join(message, f"feasible, but no force strictly inside the cones (margin {t_star:.3g})")
        return OptimizationResult(
            status,
            self.name,
            out.iterations,
            time.perf_counter() - started,
            problem,
            np.inf if status == INFEASIBLE else np.nan,
            None,
            None,
            message,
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
        if np.linalg.norm(grasp.wrench_residual(problem.wrench)) > RANGE_RTOL * max(
            float(np.linalg.norm(problem.wrench)), 1e-300
        ):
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
            return _value(t), ""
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
        if out.has_solution and dx.value is not None and _value(normals) > 0.5:
            return np.array(dx.value, dtype=float)
        return None

    def capacity(self, problem: CapacityProblem) -> CapacityResult:
        """Wrench capacity: ``max s`` s.t. ``G x = F0 + s d``, cones, bounds."""
        started = time.perf_counter()
        model, out = self._run(lambda: self.build_capacity(problem), started)
        if out.has_solution and model.x.value is not None:
            return CapacityResult(
                out.status,
                self.name,
                out.iterations,
                out.seconds,
                problem,
                _value(model.scalar),
                np.array(model.x.value, dtype=float),
                out.message,
            )
        if out.status == UNBOUNDED:
            return CapacityResult(
                UNBOUNDED,
                self.name,
                out.iterations,
                out.seconds,
                problem,
                np.inf,
                None,
                _join(out.message, "every multiple of the direction is feasible"),
            )
        capacity = -np.inf if out.status == INFEASIBLE else np.nan
        message = out.message
        if out.status == INFEASIBLE:
            message = _join(message, "no multiple of the direction added to the base wrench is feasible")
        return CapacityResult(out.status, self.name, out.iterations, out.seconds, problem, capacity, None, message)

    def parametrized_maxdet(self, problem: OptimizationProblem) -> ParametrizedMaxdet:
        """A reusable MAXDET problem with this backend's settings (see ``ParametrizedMaxdet``)."""
        return ParametrizedMaxdet(
            problem,
            solver=self.solver,
            form=self.form,
            tol=self.tol,
            verbose=self.verbose,
            solver_options=self.solver_options,
        )


class ParametrizedMaxdet:
    """MAXDET built once with cvxpy Parameters for the wrench ``F`` and the bound vector ``b``.

    ``min w^T x - ln det P(x)`` s.t. ``G x = F``, ``A x <= b``: the grasp, ``A`` (the bound rows of
    ``template.bounds``) and the weights are fixed; ``solve`` changes ``F`` and ``b`` and solves
    again without rebuilding (the problem is DPP: cvxpy canonicalizes it once).
    ``form`` defaults to ``"soc"``, the faster closed-form barrier.
    """

    def __init__(
        self,
        template: OptimizationProblem,
        solver: str = "CLARABEL",
        form: str = "soc",
        tol: float | None = None,
        verbose: bool = False,
        solver_options: Mapping[str, Any] | None = None,
    ) -> None:
        if template.objective != "maxdet":
            raise InvalidInputError("objective", template.objective, "ParametrizedMaxdet needs 'maxdet'")
        if form not in FORMS:
            raise InvalidInputError("form", form, f"choose one of {', '.join(FORMS)}")
        self.template = template
        self.solver = check_solver_installed(solver)
        self.form = form
        self.verbose = bool(verbose)
        self._options = {**_tolerance_options(self.solver, tol), **dict(solver_options or {})}
        grasp = template.grasp
        A, b, _ = template.inequalities
        self.A = A
        self.wrench = cp.Parameter(6, name="F", value=np.array(template.wrench, dtype=float))
        self.x = cp.Variable(grasp.m, name="x")
        constraints: list[cp.Constraint] = [grasp.G @ self.x == self.wrench]
        self.b: cp.Parameter | None = None
        if A.shape[0]:
            self.b = cp.Parameter(A.shape[0], name="b", value=np.array(b, dtype=float))
            constraints.append(A @ self.x <= self.b)
        objective = template.weight_vector @ self.x - log_det_expression(grasp, self.x, form)
        self.problem = cp.Problem(cp.Minimize(objective), constraints)
        self.message = ""  # what the last solve had to say
        assert self.problem.is_dcp(dpp=True)  # type: ignore[call-arg], "the parametrized MAXDET must be DPP"

    @property
    def n_rows(self) -> int:
        """Number of bound rows (the length of ``b``)."""
        return int(self.A.shape[0])

    def solve_arrays(
        self, wrench: np.ndarray, b: np.ndarray | None = None
    ) -> tuple[str, np.ndarray | None, float, int]:
        """Solve for raw arrays: ``(status, x or None, objective, iterations)``."""
        self.wrench.value = np.asarray(wrench, dtype=float).reshape(6)
        if b is not None:
            b = np.asarray(b, dtype=float)
            if self.b is None and b.size:
                raise InvalidInputError("b", b.shape, "this problem was built without bound rows")
            if self.b is not None:
                if b.shape != (self.n_rows,):
                    raise InvalidInputError("b", b.shape, f"must have {self.n_rows} entries")
                self.b.value = b
        self.message = ""
        try:
            with _quiet():
                self.problem.solve(solver=self.solver, verbose=self.verbose, **self._options)
        except Exception as err:  # cvxpy.error.SolverError and the like
            self.message = f"{self.solver} failed: {type(err).__name__}: {err}"
            return SOLVER_ERROR, None, np.nan, 0
        if self.problem.status != cp.OPTIMAL:
            self.message = f"cvxpy/{self.solver} status {self.problem.status!r}"
        status = _STATUS.get(self.problem.status or cp.SOLVER_ERROR, SOLVER_ERROR)
        stats = self.problem.solver_stats
        iterations = int(stats.num_iters) if stats is not None and stats.num_iters is not None else 0
        if status in (OPTIMAL, INACCURATE) and self.x.value is not None:
            x = np.array(self.x.value, dtype=float)
            grasp = self.template.grasp
            return (
                status,
                x,
                float(self.template.weight_vector @ x) - log_det_value(grasp, x),
                iterations,
            )
        return status, None, (-np.inf if status == UNBOUNDED else np.nan), iterations

    def solve(self, wrench: np.ndarray, bounds: Bounds | None = None) -> OptimizationResult:
        """Solve for ``wrench`` and, optionally, new ``bounds`` with the same rows ``A``."""
        started = time.perf_counter()
        t = self.template
        problem = OptimizationProblem(
            t.grasp,
            t.bounds if bounds is None else bounds,
            np.asarray(wrench, dtype=float),
            t.weights,
            "maxdet",
        )
        A, b, _ = problem.inequalities
        if bounds is not None and (A.shape != self.A.shape or not np.array_equal(A, self.A)):
            raise InvalidInputError(
                "bounds",
                "...",
                "must have the same rows A x <= b as the template; build a new ParametrizedMaxdet",
            )
        status, x, objective, iterations = self.solve_arrays(problem.wrench, b)
        return OptimizationResult(
            status,
            "cvxpy",
            iterations,
            time.perf_counter() - started,
            problem,
            objective,
            x,
            None,
            self.message,
        )


@contextmanager
def _quiet() -> Iterator[None]:
    """Silence the warnings cvxpy adds to a status handgrasp reports anyway."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
        warnings.filterwarnings("ignore", message="(invalid value|divide by zero) encountered", category=RuntimeWarning)
        yield


def _value(expression: Any) -> float:
    """The value of a scalar cvxpy expression after a solve."""
    return float(np.asarray(expression.value, dtype=float))


def _normalized(y: np.ndarray | None, nu: np.ndarray | None) -> Certificate | None:
    if y is None or nu is None:
        return None
    norm = float(np.sqrt(y @ y + nu @ nu))
    if not np.isfinite(norm) or norm == 0.0:
        return None
    return Certificate(y / norm + 0.0, nu / norm + 0.0)


def dual_cone_constraints(grasp: Grasp, s: cp.Expression, sigma: cp.Expression | float = 0.0) -> list[cp.Constraint]:
    """``s_i - sigma e3 in K_i*`` for every contact (dual-cone margin ``>= sigma``).

    The dual cones in closed form (``handgrasp.core.cones.dual_cone_margin``): pcwf
    ``mu |s_t| <= s3``; sfce ``|(mu s1, mu s2, mu_t s4)| <= s3``; sfcl ``mu |s_t| <= s3`` and
    ``mu_t |s4| <= s3``.
    """
    out: list[cp.Constraint] = []
    for c, start in zip(grasp.contacts, grasp.offsets[:-1], strict=True):
        si = s[int(start) : int(start) + c.dim]
        top = si[2] - sigma
        if c.model == "pcwf":
            out.append(cp.SOC(top, c.mu * si[:2]))
        elif c.model == "sfce":
            assert c.mu_t is not None
            out.append(cp.SOC(top, cp.hstack([c.mu * si[0], c.mu * si[1], c.mu_t * si[3]])))
        else:
            assert c.mu_t is not None
            out.append(cp.SOC(top, c.mu * si[:2]))
            out.append(cp.abs(c.mu_t * si[3]) <= top)
    return out


def certificate_problem(
    problem: ExistenceProblem,
) -> tuple[cp.Problem, cp.Variable, cp.Variable | None]:
    """The most interior infeasibility certificate:

    ``max sigma`` s.t. ``s = A^T nu - G^T y``, ``s_i - sigma e3 in K_i*``, ``y.F - nu.b = 1``,
    ``nu >= 0``, ``sigma <= 1``. Its optimum is ``> 0`` when some certificate has ``s`` strictly
    inside ``K*`` (always so with a full force box). Returns the problem, ``y`` and ``nu``
    (None without bound rows).
    """
    grasp = problem.grasp
    A, b, _ = problem.inequalities
    y, sigma = cp.Variable(6, name="y"), cp.Variable(name="sigma")
    s = -(grasp.G.T @ y)
    gap = y @ problem.wrench
    constraints: list[cp.Constraint] = [sigma <= 1]
    nu = None
    if A.shape[0]:
        nu = cp.Variable(A.shape[0], name="nu", nonneg=True)
        s = s + A.T @ nu
        gap = gap - nu @ b
    constraints += [gap == 1, *dual_cone_constraints(grasp, s, sigma)]
    return cp.Problem(cp.Maximize(sigma), constraints), y, nu


def _join(*parts: str) -> str:
    return "; ".join(p for p in parts if p)
