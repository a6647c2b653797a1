"""The batch methods' path for many problems of one contact layout: their grasps stacked.

``NativeSolver.force_closure_batch``, ``existence_batch``, ``capacity_batch`` and
``optimization_batch`` (MAXDET, cold starts) come here with numba installed: the problems are
grouped by what their arrays depend on (models and friction; with bounds, also the number of
bound rows: each problem keeps its own rows), the grasp maps of a group are stacked and
answered by ``arrays`` (one stacked SVD, then one compiled call for the set-up and solve of
every problem, in parallel), and the result objects are built from its arrays. Every step is
the arithmetic of one problem alone, so the results are the same, to the bit
(``tests/test_stacked_batches.py``); an existence "no" takes its certificate from the
kernel's point, as the general path does from its own. What this path does not answer (a group
too small, a wrench outside range(G), a method that did not converge, a "no" of the blocks
per contact) goes to the general path, which classifies it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ...core.contacts import layout_of
from ...core.grasp import RANK_RTOL
from ...core.problems import CapacityProblem, ExistenceProblem, ForceClosureProblem, OptimizationProblem
from ...core.results import OPTIMAL, CapacityResult, ExistenceResult, ForceClosureResult, OptimizationResult
from .arrays import (
    capacity_factored,
    closure_factored,
    existence_factored,
    factor_maps,
    factored_from,
    maxdet_factored,
    row_weights,
)

if TYPE_CHECKING:
    from .solver import NativeSolver

#: Problems of one layout from which a batch takes the stacked path (below, the general one).
STACKED_MIN = 2


def _groups(problems: Sequence, key: Callable) -> list[list[int]]:
    """Indices of the problems per ``key`` (problems whose grasp has the default rank
    tolerance and whose key is not None), in groups of at least :data:`STACKED_MIN`."""
    groups: dict = {}
    for i, prob in enumerate(problems):
        if prob.grasp.rank_rtol == RANK_RTOL:
            k = key(prob)
            if k is not None:  # None: not for this path
                groups.setdefault(k, []).append(i)
    return [idx for idx in groups.values() if len(idx) >= STACKED_MIN]


def _factored(problems: Sequence, idx: list[int]):
    """The problems' grasps ``idx`` stacked and factored (``arrays.factor_maps``). Each grasp
    keeps its SVD (``Grasp._svd``: LAPACK factors each matrix of a stack alone, so the same
    numbers), and grasps that all have one are not factored again: a sweep asks each of its
    grasps three questions, a batch each."""
    grasps = [problems[i].grasp for i in idx]
    G = np.stack([g.G for g in grasps])
    L = np.array([g.length_scale for g in grasps])
    if all("_svd" in g.__dict__ for g in grasps):
        svds = [g._svd for g in grasps]
        return factored_from(G, row_weights(L), *(np.stack([svd[k] for svd in svds]) for k in range(3)))
    f = factor_maps(G, L)
    for j, g in enumerate(grasps):
        g.__dict__.setdefault("_svd", (f.U[j], f.sv[j], f.Vt[j]))
    return f


def _friction(problem):
    """The contact layout, ``mu`` and ``mu_t`` of a problem's grasp."""
    contacts = problem.grasp.contacts
    layout = layout_of(tuple(c.model for c in contacts))
    return layout, tuple(c.mu for c in contacts), tuple(c.mu_t for c in contacts)


def _layout_and_rows(problem):
    """What a group of problems with bounds shares: models and friction, the number of rows."""
    return problem.grasp.friction, len(problem.inequalities[1])


def _rows(problems: Sequence, idx: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """The rows ``A (b, nl, m)``, ``b (b, nl)`` of the problems ``idx`` (each its own bounds)."""
    rows = [problems[i].inequalities for i in idx]
    return np.array([r[0] for r in rows], dtype=float), np.array([r[1] for r in rows], dtype=float)


def _with_rest(problems: Sequence, results: list, general: Callable) -> list:
    """``results`` with the problems still unanswered (None) answered by ``general``."""
    rest = [i for i, r in enumerate(results) if r is None]
    if rest:
        for i, r in zip(rest, general([problems[i] for i in rest])):
            results[i] = r
    return results


def closure_result(solver: NativeSolver, out, j: int, problem: ForceClosureProblem, elapsed: float):
    """The :class:`ForceClosureResult` of problem ``j`` of ``arrays.closure_factored``'s answer
    ``out`` (answered there); ``elapsed``: its share of the time [s]."""
    rank, margin = int(out.rank[j]), float(out.margin[j])
    closure, message = solver.closure_verdict(rank, margin)
    return ForceClosureResult.of_fields(
        status=OPTIMAL,
        solver=solver.name,
        iterations=int(out.iterations[j]),
        solve_time=elapsed,
        problem=problem,
        has_force_closure=closure,
        rank=rank,
        margin=margin,
        internal_force=out.internal_force[j],
        message=message,
    )


def existence_result(solver: NativeSolver, out, j: int, problem: ExistenceProblem, elapsed: float):
    """The :class:`ExistenceResult` ("yes") of problem ``j`` of ``arrays.existence_factored``'s
    answer ``out``."""
    return ExistenceResult.of_fields(
        status=OPTIMAL,
        solver=solver.name,
        iterations=int(out.iterations[j]),
        solve_time=elapsed,
        problem=problem,
        feasible=True,
        margin=float(out.margin[j]),
        force=out.force[j],
        certificate=None,
        message="",
    )


def capacity_result(solver: NativeSolver, out, j: int, problem: CapacityProblem, elapsed: float):
    """The :class:`CapacityResult` of problem ``j`` of ``arrays.capacity_factored``'s answer ``out``."""
    return CapacityResult.of_fields(
        status=OPTIMAL,
        solver=solver.name,
        iterations=int(out.iterations[j]),
        solve_time=elapsed,
        problem=problem,
        capacity=float(out.capacity[j]),
        force=out.force[j],
        message="",
    )


def maxdet_result(solver: NativeSolver, out, j: int, problem: OptimizationProblem, objective: float, elapsed: float):
    """The :class:`OptimizationResult` of problem ``j`` of ``arrays.maxdet_factored``'s answer
    ``out``, whose ``objective`` the solver vouched for."""
    return OptimizationResult.of_fields(
        status=OPTIMAL,
        solver=solver.name,
        iterations=int(out.iterations[j]),
        solve_time=elapsed,
        problem=problem,
        objective=objective,
        force=out.force[j],
        history=None,
        message="",
    )


def force_closure_batch(
    solver: NativeSolver, problems: Sequence[ForceClosureProblem], general: Callable
) -> list[ForceClosureResult]:
    """Force closure of ``problems`` (module docstring); ``general`` answers the rest."""
    results: list = [None] * len(problems)
    for idx in _groups(problems, lambda p: p.grasp.friction):
        start = time.perf_counter()
        layout, mu, mu_t = _friction(problems[idx[0]])
        out = closure_factored(_factored(problems, idx), layout, mu, mu_t, solver.gap_tol, solver.max_iter)
        elapsed = (time.perf_counter() - start) / len(idx)
        for j in np.flatnonzero(out.answered).tolist():
            results[idx[j]] = closure_result(solver, out, j, problems[idx[j]], elapsed)
    return _with_rest(problems, results, general)


def existence_batch(
    solver: NativeSolver, problems: Sequence[ExistenceProblem], general: Callable
) -> list[ExistenceResult]:
    """Existence of ``problems`` (module docstring): the answers of the null-space kernel here,
    a "no" with its certificate (``NativeSolver._existence_no_at``), the rest by ``general``."""
    results: list = [None] * len(problems)
    for idx in _groups(problems, _layout_and_rows):
        start = time.perf_counter()
        layout, mu, mu_t = _friction(problems[idx[0]])
        wrenches = np.array([problems[i].wrench for i in idx], dtype=float)
        A, b = _rows(problems, idx)
        out = existence_factored(
            _factored(problems, idx), wrenches, layout, mu, mu_t, A, b, solver.gap_tol, solver.max_iter
        )
        elapsed = (time.perf_counter() - start) / len(idx)
        for j in np.flatnonzero(out.answered).tolist():
            results[idx[j]] = existence_result(solver, out, j, problems[idx[j]], elapsed)
        for j, (v, iterations) in out.nos.items():  # a "no": its certificate from the kernel's point
            results[idx[j]] = solver._existence_no_at(problems[idx[j]], v, iterations, elapsed)
    return _with_rest(problems, results, general)


def capacity_batch(
    solver: NativeSolver, problems: Sequence[CapacityProblem], general: Callable
) -> list[CapacityResult]:
    """Wrench capacities of ``problems`` (module docstring): where the primal-dual method answers
    both phases here, the rest (a direction outside range(G), no interior, unbounded) by
    ``general``."""
    results: list = [None] * len(problems)
    for idx in _groups(problems, _layout_and_rows):
        start = time.perf_counter()
        layout, mu, mu_t = _friction(problems[idx[0]])
        directions = np.array([problems[i].direction for i in idx], dtype=float)
        bases = np.array([problems[i].base_wrench for i in idx], dtype=float)
        A, b = _rows(problems, idx)
        out = capacity_factored(
            _factored(problems, idx), directions, bases, layout, mu, mu_t, A, b, solver.gap_tol, solver.max_iter
        )
        elapsed = (time.perf_counter() - start) / len(idx)
        for j in np.flatnonzero(out.answered).tolist():
            results[idx[j]] = capacity_result(solver, out, j, problems[idx[j]], elapsed)
    return _with_rest(problems, results, general)


def optimization_batch(
    solver: NativeSolver, problems: Sequence[OptimizationProblem], general: Callable
) -> list[OptimizationResult]:
    """MAXDET forces of ``problems`` (module docstring): where the primal-dual method converges
    to a point the solver can vouch for (``solver.checked_maxdet_objective``); the rest (other
    objectives, a wrench outside range(G), no convergence) by ``general``."""
    from .solver import checked_maxdet_objective

    results: list = [None] * len(problems)

    def key(p):
        return _layout_and_rows(p) if p.objective == "maxdet" else None

    for idx in _groups(problems, key):
        start = time.perf_counter()
        layout, _, _ = _friction(problems[idx[0]])
        sub = [problems[i] for i in idx]
        out = maxdet_factored(
            _factored(problems, idx),
            np.array([p.wrench for p in sub], dtype=float),
            np.array([p.weight_vector for p in sub]),
            layout,
            sub[0].grasp.friction,
            [p.inequalities[:2] for p in sub],
        )
        elapsed = (time.perf_counter() - start) / len(idx)
        for j in np.flatnonzero(out.answered).tolist():
            prob = sub[j]
            value = checked_maxdet_objective(prob, out.force[j])
            if value is None:  # never report a point we cannot vouch for
                continue
            results[idx[j]] = maxdet_result(solver, out, j, prob, value, elapsed)
    return _with_rest(problems, results, general)
