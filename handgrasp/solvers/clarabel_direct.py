"""The wrench capacity as Clarabel's own conic program, without cvxpy's modelling layer.

``max s`` s.t. ``G x - s d = F0``, every arrow piece ``(c.x, D x)`` in its second-order cone
(``c.x >= 0`` for a first-order piece), ``A x <= b``: the program of the cvxpy backend's ``soc``
form, written straight into Clarabel's ``A y + z = b, z in K`` with ``y = (x, s)``. Clarabel's
homogeneous embedding needs no interior, which is what the ``auto`` backend asks it for where
the native solver finds none (``fallback.py``): the same answer as through cvxpy, without
cvxpy's several milliseconds of canonicalization per problem.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..core.problems import CapacityProblem
from ..core.results import (
    INACCURATE,
    INFEASIBLE,
    MAX_ITERATIONS,
    OPTIMAL,
    SOLVER_ERROR,
    UNBOUNDED,
    CapacityResult,
)

#: The name in a result's ``solver`` field.
NAME = "clarabel"


def _statuses(clarabel: Any) -> dict[Any, str]:
    S = clarabel.SolverStatus
    table = {
        "Solved": OPTIMAL,
        "AlmostSolved": INACCURATE,
        "PrimalInfeasible": INFEASIBLE,
        "AlmostPrimalInfeasible": INACCURATE,
        "DualInfeasible": UNBOUNDED,
        "AlmostDualInfeasible": INACCURATE,
        "MaxIterations": MAX_ITERATIONS,
        "MaxTime": MAX_ITERATIONS,
    }
    return {getattr(S, name): status for name, status in table.items() if hasattr(S, name)}


def capacity_program(problem: CapacityProblem) -> tuple[Any, np.ndarray, Any, np.ndarray, list[Any]]:
    """``(P, q, A, b, cones)`` of Clarabel for the capacity of ``problem`` (``y = (x, s)``;
    ``P = 0``, ``q = -e_s``): the balance as a zero cone, the bound rows and first-order pieces
    as one nonnegative cone, then one second-order cone per arrow piece of order >= 2."""
    import clarabel
    from scipy import sparse

    g = problem.grasp
    m = g.m
    C, D, qs = g.cones.C, g.cones.D, g.cones.q
    A_bounds, b_bounds, _ = problem.inequalities
    blocks = [np.hstack([g.G, -problem.direction[:, None]])]
    rhs = [np.asarray(problem.base_wrench, dtype=float)]
    cones = [clarabel.ZeroConeT(6)]
    first = np.flatnonzero(qs == 1)
    nonneg = np.hstack([np.vstack([A_bounds, -C[first]]), np.zeros((A_bounds.shape[0] + first.size, 1))])  # c.x >= 0
    if nonneg.shape[0]:
        blocks.append(nonneg)
        rhs.append(np.concatenate([b_bounds, np.zeros(first.size)]))
        cones.append(clarabel.NonnegativeConeT(nonneg.shape[0]))
    for j in np.flatnonzero(qs >= 2):
        q = int(qs[j])
        piece = np.vstack([C[j][None], D[j, : q - 1]])  # (c.x, D x) in the cone: z = -(-piece) y
        blocks.append(np.hstack([-piece, np.zeros((q, 1))]))
        rhs.append(np.zeros(q))
        cones.append(clarabel.SecondOrderConeT(q))
    A = sparse.csc_matrix(np.vstack(blocks))
    P = sparse.csc_matrix((m + 1, m + 1))
    c = np.zeros(m + 1)
    c[m] = -1.0
    return P, c, A, np.concatenate(rhs), cones


def capacity(problem: CapacityProblem, tol: float | None = None) -> CapacityResult:
    """The capacity of ``problem`` by Clarabel (``tol``: its gap and feasibility tolerances;
    None keeps Clarabel's defaults, as the cvxpy backend does)."""
    import clarabel

    started = time.perf_counter()
    P, c, A, b, cones = capacity_program(problem)
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    if tol is not None:
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = float(tol)
    try:
        solution = clarabel.DefaultSolver(P, c, A, b, cones, settings).solve()
    except Exception as err:  # noqa: BLE001 - a failed factorization, a rejected setting
        return CapacityResult(
            status=SOLVER_ERROR,
            solver=NAME,
            iterations=0,
            solve_time=time.perf_counter() - started,
            problem=problem,
            capacity=np.nan,
            force=None,
            message=f"Clarabel failed: {type(err).__name__}: {err}",
        )
    status = _statuses(clarabel).get(solution.status, SOLVER_ERROR)
    common = dict(solver=NAME, iterations=int(solution.iterations), problem=problem)
    common["solve_time"] = time.perf_counter() - started
    detail = "" if status == OPTIMAL else f"Clarabel status {solution.status}"
    y = np.array(solution.x, dtype=float)
    solved = solution.status in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved)
    if solved and y.shape == (problem.grasp.m + 1,) and np.isfinite(y).all():
        return CapacityResult(status=status, capacity=float(y[-1]), force=y[:-1], message=detail, **common)
    if status == UNBOUNDED:
        message = "every multiple of the direction is feasible"
        return CapacityResult(status=UNBOUNDED, capacity=np.inf, force=None, message=message, **common)
    if status == INFEASIBLE:
        message = "no multiple of the direction added to the base wrench is feasible"
        return CapacityResult(status=INFEASIBLE, capacity=-np.inf, force=None, message=message, **common)
    return CapacityResult(status=status, capacity=np.nan, force=None, message=detail, **common)
