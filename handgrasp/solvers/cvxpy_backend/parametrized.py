"""``ParametrizedMaxdet``: MAXDET built once with cvxpy Parameters, solved many times."""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import cvxpy as cp
import numpy as np

from ...core.exceptions import InvalidInputError
from ...core.problems import (
    Bounds,
    OptimizationProblem,
)
from ...core.results import (
    INACCURATE,
    INFEASIBLE,
    OPTIMAL,
    SOLVER_ERROR,
    UNBOUNDED,
    OptimizationResult,
)
from .formulation import (
    FORMS,
    STATUS,
    check_solver_installed,
    log_det_expression,
    log_det_value,
    quiet,
    tolerance_options,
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
        self._options = {**tolerance_options(self.solver, tol), **dict(solver_options or {})}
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
            with quiet():
                self.problem.solve(solver=self.solver, verbose=self.verbose, **self._options)
        except Exception as err:  # cvxpy.error.SolverError and the like
            self.message = f"{self.solver} failed: {type(err).__name__}: {err}"
            return SOLVER_ERROR, None, np.nan, 0
        if self.problem.status != cp.OPTIMAL:
            self.message = f"cvxpy/{self.solver} status {self.problem.status!r}"
        status = STATUS.get(self.problem.status or cp.SOLVER_ERROR, SOLVER_ERROR)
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
        return (
            status,
            None,
            (-np.inf if status == UNBOUNDED else (np.inf if status == INFEASIBLE else np.nan)),
            iterations,
        )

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
            status=status,
            solver="cvxpy",
            iterations=iterations,
            solve_time=time.perf_counter() - started,
            problem=problem,
            objective=objective,
            force=x,
            history=None,
            message=self.message,
        )
