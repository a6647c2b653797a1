"""One question in one compiled call: the native solver's path for a single force-closure,
existence or capacity problem where the primal-dual method answers (``setup_kernels``'s
``closure_solve_one``, ``existence_solve_one``, ``capacity_one``). Each is the arithmetic of the
general path of ``solver.py`` (the same numbers, to the bit, tested against a batch) without
its Python between the steps; each returns None where it does not answer, and the general path
then runs and classifies (iteration limits, a "no" with its certificate, no interior).
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from ...core.cones import friction_layout
from ...core.problems import CapacityProblem, ExistenceProblem
from ...core.results import INFEASIBLE, OPTIMAL, CapacityResult, ExistenceResult, ForceClosureResult
from . import blocks as _blocks
from . import certificates
from .constants import CERTIFICATE_ACCEPT_TOL, NEWTON_TOL, PULL, UNBOUNDED_LIMIT
from .maxdet import scale_of
from .memo import on_grasp, per_object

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


def force_closure_one(solver: NativeSolver, prob, X0a, Na, bar, v0, start: float) -> ForceClosureResult | None:
    """One grasp's margin in one compiled call (``setup_kernels.closure_solve_one``): the
    arithmetic of ``maximize_margin`` where the primal-dual method converges (the same
    numbers, to the bit); None elsewhere (the general path then answers)."""
    from . import margins as _margins
    from . import setup_kernels as _setup

    if not _margins.PRIMAL_DUAL or bar.r0.shape[1]:
        return None
    code, v, iterations = _setup.closure_solve_one(
        bar.s0[0], bar.Sv[0], bar.u0[0], bar.Uv[0], bar.q, v0[0], float(solver.gap_tol),
        min(_margins.PRIMAL_DUAL_MAX_ITER, int(solver.max_iter)), UNBOUNDED_LIMIT,
        _margins.last_tau(bar.degree, solver.gap_tol), NEWTON_TOL, int(solver.max_iter),
    )  # fmt: skip
    if code != 0:
        return None
    p = Na.shape[2]
    return _closure(solver, prob, iterations, float(v[-1]), X0a[0] + Na[0] @ v[:p], start)


def force_closure_lean(solver: NativeSolver, prob, start: float) -> ForceClosureResult | None:
    """One grasp's margin by the three compiled steps of ``closure_setup`` and
    :func:`force_closure_one` called in a row (``closure_basis_one``, ``closure_barrier_one``,
    ``closure_solve_one``: the same arrays, the same numbers) without the stacked set-up and
    its barrier object around them, which cost more than the steps on a grasp of a few contacts
    (about 20 us). The steps' arrays are kept on the grasp (:func:`_lean_setup`). None where
    they do not answer: a normalization barely reachable (the SVD route) or a run that does
    not converge; the general path then runs."""
    from . import margins as _margins
    from . import setup_kernels as _setup

    if not _margins.PRIMAL_DUAL:
        return None
    setup = on_grasp(prob.grasp, "_closure_lean", _lean_setup)
    if setup is False:
        return None
    x0, N, s0, Sv, u0, Uv, v0, q = setup
    code, v, iterations = _setup.closure_solve_one(
        s0, Sv, u0, Uv, q, v0, float(solver.gap_tol), min(_margins.PRIMAL_DUAL_MAX_ITER, int(solver.max_iter)),
        UNBOUNDED_LIMIT, _margins.last_tau(float(q.sum() + 0), solver.gap_tol), NEWTON_TOL, int(solver.max_iter),
    )  # fmt: skip
    if code != 0:
        return None
    return _closure(solver, prob, iterations, float(v[-1]), x0 + N @ v[: N.shape[1]], start)


def _lean_setup(g):
    """``(x0, N, s0, Sv, u0, Uv, v0, q)`` of :func:`force_closure_lean` for grasp ``g`` (those
    of ``margins.closure_basis`` and ``setup_kernels.closure_barrier_one``), or False where the
    normalization is barely reachable (``closure_basis`` then takes its SVD route)."""
    from . import margins as _margins
    from . import setup_kernels as _setup

    normal = g.normal_index
    x0, N, norm_a = _setup.closure_basis_one(g.null_space, normal)
    if not norm_a > _margins.CLOSURE_NORMALIZATION_RTOL * math.sqrt(normal.size):
        return False
    cones = g.cones
    return (x0, N, *_setup.closure_barrier_one(x0, N, cones.C, cones.D), cones.q.astype(float))


def force_closure_blocks(solver: NativeSolver, prob, start: float) -> ForceClosureResult | None:
    """One grasp's margin by blocks per contact (``blocks.closure_margins``, for grasps with
    many components; as a batch answers it, to the bit); None where it does not answer."""
    g = prob.grasp
    if g.m - g.rank < 2:  # no room for a basis of the rest: the general path decides
        return None
    codes, v, iterations = _blocks.closure_margins(
        g._svd[2][None], np.array([g.rank]), friction_layout(g.contacts), solver.gap_tol, solver.max_iter
    )
    if codes[0] != 0:
        return None
    return _closure(solver, prob, iterations[0], float(v[0, -1]), v[0, :-1], start)


def existence_one(solver: NativeSolver, prob: ExistenceProblem, start: float) -> ExistenceResult | None:
    """One existence "yes" in one compiled call (``setup_kernels.existence_solve_one``) on the
    arrays of ``margins._existence_parts``, made here by the same compiled functions without
    its stacking (:func:`_existence_lean`): the arithmetic of the general path (the same
    numbers, to the bit); None for anything else (a "no" needs the path's certificate)."""
    from . import barrier_kernels as _kernels
    from . import margins as _margins
    from . import setup_kernels as _setup

    if not _margins.PRIMAL_DUAL or not prob.grasp.in_range(prob.wrench):
        return None
    if _blocks.uses_blocks(prob.grasp.m):
        quick = existence_blocks(solver, prob, start)
        if quick is not None:
            return quick
    g = prob.grasp
    A0, b0, _ = prob.inequalities
    C, D, q, N, Sv, Uv, c0, A, Rv = _existence_lean(g, A0)
    x0 = g.particular_force(prob.wrench)
    scale = scale_of(x0, b0)
    X0 = x0 / scale
    s0, u0, r0, v0 = _kernels.existence_start_one(C, D, A, X0, b0 / scale, 1.0 / scale, N.shape[1])
    degree = float(q.sum() + r0.shape[1])
    code, v, iterations = _setup.existence_solve_one(
        s0[0], Sv, u0[0], Uv, q, r0[0], Rv, c0, v0[0], float(solver.gap_tol),
        min(_margins.PRIMAL_DUAL_MAX_ITER, int(solver.max_iter)), UNBOUNDED_LIMIT,
        _margins.last_tau(degree, solver.gap_tol), NEWTON_TOL, int(solver.max_iter),
    )  # fmt: skip
    if code != 0:
        return None
    p = N.shape[1]
    t = float(v[-1] * scale)
    if not t >= -solver.gap_tol * 10 * scale:  # (t >= 0 here) as the general path decides
        return None
    return _exists(solver, prob, iterations, t, scale * (X0 + N @ v[:p]), start)


def _existence_lean(g, A0: np.ndarray):
    """``C, D, q, N, Sv, Uv, c0, A, Rv`` of one grasp's existence barrier for the bound rows
    ``A0``: ``margins._existence_fixed`` and ``_existence_rows`` without their batch axis (the
    same compiled ``margin_maps_one`` and ``rows_map_one`` on the same values). The grasp's part
    is kept on the grasp, the rows' per read-only ``A0`` (as there)."""
    from . import setup_kernels as _setup
    from .margins import _ROW_CACHE_SIZE

    def fixed_of(grasp):
        cones = grasp.cones
        N = grasp.null_space
        return (cones.C, cones.D, cones.q.astype(float), N, *_setup.margin_maps_one(N, cones.C, cones.D, PULL))

    fixed = on_grasp(g, "_existence_lean", fixed_of)
    N = fixed[3]

    def rows():
        A = np.ascontiguousarray(A0, dtype=float)
        return A, _setup.rows_map_one(A, N)

    if A0.flags.writeable:  # only arrays that cannot change under the cache
        return (*fixed, *rows())
    return (
        *fixed,
        *per_object(g.__dict__.setdefault("_existence_lean_rows", {}), (A0,), rows, _ROW_CACHE_SIZE),
    )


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
        g._svd[2][None], np.array([g.rank]), friction_layout(g.contacts), A0[None], row_contact[None],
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
            g._svd[2][None], np.array([g.rank]), friction_layout(g.contacts), A0[None], row_contact[None],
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
