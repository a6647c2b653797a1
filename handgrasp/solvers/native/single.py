"""One question in one compiled call: the native solver's path for a single force-closure,
existence or capacity problem where the primal-dual method answers (``setup_kernels``'s
``closure_solve_one``, ``solve_stack_serial`` on a batch of one, ``capacity_one``). Each is the
arithmetic of the general path of ``solver.py`` (the same numbers, to the bit, tested against a
batch) without its Python between the steps (an existence "no" with its certificate from the
kernel's point); each returns None where it does not answer, and the general path then runs
and classifies (iteration limits, no interior).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from ...core.problems import CapacityProblem, ExistenceProblem
from ...core.results import INFEASIBLE, OPTIMAL, CapacityResult, ExistenceResult, ForceClosureResult
from . import blocks as _blocks
from . import certificates
from .constants import CERTIFICATE_ACCEPT_TOL, NEWTON_TOL, PULL, UNBOUNDED_LIMIT
from .maxdet import scale_of

if TYPE_CHECKING:
    from .solver import NativeSolver


def _closure(solver: NativeSolver, prob, iterations, margin: float, x: np.ndarray, start: float):
    """The :class:`ForceClosureResult` of a margin answered here (the solver's verdict)."""
    rank = prob.grasp.rank
    closure, message = solver.closure_verdict(rank, margin)
    return ForceClosureResult(
        status=OPTIMAL,
        solver=solver.name,
        iterations=int(iterations),
        solve_time=time.perf_counter() - start,
        problem=prob,
        has_force_closure=closure,
        rank=rank,
        margin=margin,
        internal_force=x,
        message=message,
    )


def _exists(solver: NativeSolver, prob, iterations, t: float, force: np.ndarray, start: float) -> ExistenceResult:
    """The :class:`ExistenceResult` of a "yes" answered here (``t``: the margin)."""
    return ExistenceResult(
        status=OPTIMAL,
        solver=solver.name,
        iterations=int(iterations),
        solve_time=time.perf_counter() - start,
        problem=prob,
        feasible=True,
        margin=min(t, 1.0),
        force=force,
        certificate=None,
        message="",
    )


def _capacity(solver: NativeSolver, prob, iterations, capacity: float, force: np.ndarray, start: float):
    """The :class:`CapacityResult` of a capacity answered here."""
    return CapacityResult(
        status=OPTIMAL,
        solver=solver.name,
        iterations=int(iterations),
        solve_time=time.perf_counter() - start,
        problem=prob,
        capacity=capacity,
        force=force,
    )


def force_closure_one(solver: NativeSolver, prob, start: float) -> ForceClosureResult | None:
    """One grasp's margin in one compiled call (``setup_kernels.closure_solve_one``) on the
    grasp's basis and barrier (``margins.closure_one``, kept on the grasp): the arithmetic of
    ``maximize_margin`` where the primal-dual method converges (the same numbers, to the bit),
    without the stacked set-up around it; None where the normalization cannot be met or the
    run does not converge (the general path then answers)."""
    from . import margins as _margins
    from . import setup_kernels as _setup

    if not _margins.PRIMAL_DUAL:
        return None
    x0, N, feasible, s0, Sv, u0, Uv, v0, q = _margins.closure_one(prob.grasp)
    if not feasible:
        return None
    code, v, iterations = _setup.closure_solve_one(
        s0, Sv, u0, Uv, q, v0, float(solver.gap_tol), min(_margins.PRIMAL_DUAL_MAX_ITER, int(solver.max_iter)),
        UNBOUNDED_LIMIT, _margins.last_tau(float(q.sum() + 0), solver.gap_tol), NEWTON_TOL, int(solver.max_iter),
    )  # fmt: skip
    if code != 0:
        return None
    return _closure(solver, prob, iterations, float(v[-1]), x0 + N @ v[: N.shape[1]], start)


def force_closure_blocks(solver: NativeSolver, prob, start: float) -> ForceClosureResult | None:
    """One grasp's margin by blocks per contact (``blocks.closure_margins``, for grasps with
    many components; as a batch answers it, to the bit); None where it does not answer."""
    g = prob.grasp
    if g.m - g.rank < 2:  # no room for a basis of the rest: the general path decides
        return None
    codes, v, iterations = _blocks.closure_margins(
        g._svd[2][None], np.array([g.rank]), g.friction, solver.gap_tol, solver.max_iter
    )
    if codes[0] != 0:
        return None
    return _closure(solver, prob, iterations[0], float(v[0, -1]), v[0, :-1], start)


def existence_one(solver: NativeSolver, prob: ExistenceProblem, start: float) -> ExistenceResult | None:
    """One existence question in one compiled call: a batch of one of the stacked kernel
    (``setup_kernels.solve_stack_serial``: the barrier's maps, its start and the margin, as a
    batch runs them per problem, so the same numbers, to the bit). On a new grasp the Python
    between the four steps and their kept arrays cost more than the steps (about 20 us of a
    box grasp's 115). A "no" gets its certificate from the kernel's point
    (``NativeSolver._existence_no_at``); None where the kernel does not answer."""
    from . import margins as _margins
    from . import setup_kernels as _setup

    g = prob.grasp
    if not _margins.PRIMAL_DUAL or not g.in_range(prob.wrench):
        return None
    if _blocks.uses_blocks(g.m):
        quick = existence_blocks(solver, prob, start)
        if quick is not None:
            return quick
    A0, b0, _ = prob.inequalities
    x0 = g.particular_force(prob.wrench)
    scale = scale_of(x0, b0)
    xs = x0 / scale
    cones = g.cones
    q = cones.q.astype(float)
    N = g.null_space
    degree = float(q.sum() + A0.shape[0] + 1)  # the bound rows and the cap row
    # N and A0 copied: writeable arrays, the types a batch passes (one compiled version)
    codes, v, iterations = _setup.solve_stack_serial(
        _setup.EXISTENCE, cones.C, cones.D, q, np.array(N[None]), np.array(A0, dtype=float)[None],
        xs[None], (b0 / scale)[None], np.array([1.0 / scale]), np.ones(1, dtype=np.bool_), PULL,
        float(solver.gap_tol), min(_margins.PRIMAL_DUAL_MAX_ITER, int(solver.max_iter)), UNBOUNDED_LIMIT,
        _margins.last_tau(degree, solver.gap_tol), NEWTON_TOL, int(solver.max_iter),
    )  # fmt: skip
    if codes[0] != 0:
        return None
    t = float(v[0, -1] * scale)
    if not t >= -solver.gap_tol * 10 * scale:  # a "no", as the general path decides: its certificate
        return solver._existence_no_at(prob, v[0], int(iterations[0]), time.perf_counter() - start)
    return _exists(solver, prob, int(iterations[0]), t, scale * (xs + N @ v[0, :-1]), start)


def existence_blocks(solver: NativeSolver, prob: ExistenceProblem, start: float) -> ExistenceResult | None:
    """One existence question by blocks per contact (``blocks.existence_margins``: a grasp with
    many components and bound rows that each read one contact): a "yes", or a "no" with a
    certificate from the forces' central path that verifies; None where it does not answer."""
    g = prob.grasp
    A0, b0, _ = prob.inequalities
    row_contact = _blocks.rows_by_contact(A0, g.offsets)
    if row_contact is None:
        return None
    x0 = g.particular_force(prob.wrench)
    scale = scale_of(x0, b0)
    codes, v, iterations = _blocks.existence_margins(
        g._svd[2][None], np.array([g.rank]), g.friction, A0[None], row_contact[None],
        (b0 / scale)[None], np.array([1.0 / scale]), (x0 / scale)[None], np.ones(1, dtype=bool), solver.gap_tol,
        solver.max_iter,
    )  # fmt: skip
    t = float(v[0, -1] * scale)
    if codes[0] == 2 and not t >= -solver.gap_tol * 10 * scale:  # a "no": only with a proof
        certificate = certificates.block_certificate(solver, prob, v[0], row_contact, b0 / scale, scale)
        if certificate is None or not certificate.verify(g, prob.wrench, prob.bounds, tol=CERTIFICATE_ACCEPT_TOL):
            return None
        return ExistenceResult(
            status=INFEASIBLE,
            solver=solver.name,
            iterations=int(iterations[0]),
            solve_time=time.perf_counter() - start,
            problem=prob,
            feasible=False,
            margin=min(t, 1.0),
            force=None,
            certificate=certificate,
            message="",
        )
    if codes[0] not in (0, 2):
        return None
    return _exists(solver, prob, iterations[0], t, scale * v[0, :-1], start)


def capacity_one(solver: NativeSolver, prob: CapacityProblem, start: float) -> CapacityResult | None:
    """One capacity problem in one compiled call (``setup_kernels.capacity_one``): the
    arithmetic of the general path below where the primal-dual method answers both phases
    (the same numbers, to the bit); None where it does not (the general path then runs and
    classifies) or where ``d`` is not in range(G)."""
    from . import margins as _margins
    from . import setup_kernels as _setup

    g = prob.grasp
    if not _margins.PRIMAL_DUAL or not g.in_range(prob.direction):
        return None
    A0, b0, _ = prob.inequalities
    xb = g.particular_force(prob.base_wrench)
    xd = g.particular_force(prob.direction)
    scale = scale_of(xb, xd, b0)
    xb, xd = xb / scale, xd / scale
    row_contact = _blocks.rows_by_contact(A0, g.offsets) if _blocks.uses_blocks(g.m) else None
    if row_contact is not None:  # many contacts, rows of one contact each: as a batch answers it
        codes, v, iterations = _blocks.capacity_margins(
            g._svd[2][None], np.array([g.rank]), g.friction, A0[None], row_contact[None],
            (b0 / scale)[None], xb[None], xd[None], np.ones(1, dtype=bool), solver.gap_tol, solver.max_iter,
        )  # fmt: skip
        if codes[0] == 0:
            return _capacity(solver, prob, iterations[0], float(v[0, -1]), scale * v[0, :-1], start)
    N = np.concatenate([g.null_space, xd[:, None]], axis=1)
    q = g.cones.q.astype(float)
    tau2 = _margins.last_tau(float(q.sum() + A0.shape[0]), solver.gap_tol)  # phase II's last tau
    limit = min(_margins.PRIMAL_DUAL_MAX_ITER, int(solver.max_iter))
    code, v, iterations = _setup.capacity_one(
        g.cones.C, g.cones.D, q, N, np.ascontiguousarray(A0), xb, b0 / scale, PULL, float(solver.gap_tol),
        limit, UNBOUNDED_LIMIT, tau2, NEWTON_TOL, int(solver.max_iter),
    )  # fmt: skip
    if code != 0:
        return None
    return _capacity(solver, prob, iterations, float(v[-1]), scale * (xb + N @ v), start)
