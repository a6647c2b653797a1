"""Force closure and existence of many grasps of one layout on stacked arrays, without
``Grasp`` objects.

``GraspLoop.force_closure`` and ``GraspLoop.existence`` with ``(B, k, 3)`` arrays come here
(numba installed): the frames and grasp maps of all grasps at once, one stacked SVD, then per
grasp the compiled set-up and solve of a single question (``setup_kernels``), the grasps in
parallel. Every step is the arithmetic a ``Grasp`` and ``NativeSolver`` use, so the answers are
theirs to the bit (``tests/test_grasp_loop.py``). A grasp this path does not answer (a
normalization barely reachable, a wrench outside range(G), an existence "no", the primal-dual
method not converging) is marked, and the caller asks the general path for it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.cones import stack_friction_layout
from ...core.contacts import ContactLayout, contact_frames
from ...core.grasp import RANK_RTOL, grasp_maps, pseudo_inverse_of, range_verdict
from .constants import NEWTON_TOL, UNBOUNDED_LIMIT, run_in_parallel
from .margins import CLOSURE_NORMALIZATION_RTOL, PRIMAL_DUAL_MAX_ITER, last_tau


@dataclass(frozen=True)
class ClosureArrays:
    """Force closure of ``B`` grasps: ``margin (B,)`` (NaN where not answered here),
    ``answered (B,)``, ``iterations (B,)``, ``internal_force (B, m)`` (NaN rows where not
    answered), ``rank (B,)``."""

    margin: np.ndarray
    answered: np.ndarray
    iterations: np.ndarray
    internal_force: np.ndarray
    rank: np.ndarray


def length_scales(P: np.ndarray) -> np.ndarray:
    """``Grasp.length_scale`` of ``(B, k, 3)`` positions: ``max |p|``, 1 where all are 0."""
    x, y, z = P[..., 0], P[..., 1], P[..., 2]
    scale = np.sqrt(np.max(x * x + y * y + z * z, axis=-1))
    return np.where(scale > 0.0, scale, 1.0)


@dataclass(frozen=True)
class Factored:
    """The grasps of stacked arrays as far as the questions need them: ``G (B, 6, m)``, the row
    weights ``W (B, 6)``, the SVD of ``W G`` (``U, sv, Vt``) and the rank per grasp."""

    G: np.ndarray
    W: np.ndarray
    U: np.ndarray
    sv: np.ndarray
    Vt: np.ndarray
    rank: np.ndarray


def factor(P: np.ndarray, N: np.ndarray, layout: ContactLayout) -> Factored:
    """``Grasp``'s ``G``, row weights, SVD and rank of each grasp of ``P``, ``N`` ``(B, k, 3)``."""
    _, F = contact_frames(N)
    return factor_maps(grasp_maps(P, F, layout), length_scales(P))


def factor_maps(G: np.ndarray, L: np.ndarray) -> Factored:
    """:func:`factor` of grasp maps ``G (B, 6, m)`` and length scales ``L (B,)`` [m] (as
    ``Grasp.length_scale``)."""
    B = G.shape[0]
    W = np.ones((B, 6))
    W[:, 3:] = (1.0 / L)[:, None]
    U, sv, Vt = np.linalg.svd(W[:, :, None] * G, full_matrices=True)
    first = sv[:, 0]
    rank = np.where(first == 0.0, 0, np.sum(sv > RANK_RTOL * first[:, None], axis=1))
    return Factored(G, W, U, sv, Vt, rank)


@dataclass(frozen=True)
class ExistenceArrays:
    """Existence of ``B`` grasps: ``margin (B,)`` (capped at 1; NaN where not answered here),
    ``answered (B,)``, ``iterations (B,)``, ``force (B, m)`` (NaN rows where not answered)."""

    margin: np.ndarray
    answered: np.ndarray
    iterations: np.ndarray
    force: np.ndarray


def existence_arrays(
    P: np.ndarray,
    N: np.ndarray,
    wrenches: np.ndarray,
    layout: ContactLayout,
    mu: tuple[float, ...],
    mu_t: tuple[float | None, ...],
    bounds,
    gap_tol: float,
    max_iter: int,
) -> ExistenceArrays:
    """Existence of ``wrenches (B, 6)`` [N, N m] on the grasps of ``P``, ``N`` under one
    ``bounds`` for all: the "yes" answers (a "no" needs the general path's certificate)."""
    A, b = rows_of(bounds, layout.m, P.shape[0])
    return existence_factored(factor(P, N, layout), wrenches, layout, mu, mu_t, A, b, gap_tol, max_iter)


def rows_of(bounds, m: int, B: int) -> tuple[np.ndarray, np.ndarray]:
    """The rows ``A x <= b`` of one ``bounds`` for ``B`` problems: ``A (B, nl, m)``, ``b (B, nl)``."""
    A0, b0, _ = bounds.inequalities(m)
    A = np.ascontiguousarray(np.broadcast_to(A0, (B,) + A0.shape))
    return A, np.ascontiguousarray(np.broadcast_to(b0, (B,) + b0.shape))


def _layout_arrays(layout: ContactLayout, mu, mu_t, max_iter: int):
    """The stacked cone pieces of a layout, their dimensions ``q`` as floats, and the
    primal-dual method's iteration limit."""
    cones = stack_friction_layout(tuple(zip(layout.models, mu, mu_t)))
    return cones, cones.q.astype(float), min(PRIMAL_DUAL_MAX_ITER, int(max_iter))


def _no_answers(B: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A batch's answers before any: values NaN ``(B,)``, answered False, iterations 0, forces
    NaN ``(B, m)``."""
    return np.full(B, np.nan), np.zeros(B, dtype=bool), np.zeros(B, dtype=np.int64), np.full((B, m), np.nan)


def _solve_stack(kind, C, D, q, N, A, X0, b, t_cap, ok, pull, gap_tol, limit, tau, max_iter):
    """``setup_kernels.solve_stack_serial`` (or its parallel twin for a large batch with more
    than one numba thread) with the native solver's constants."""
    from . import setup_kernels as _setup

    solve = _setup.solve_stack_parallel if run_in_parallel(X0.shape[0]) else _setup.solve_stack_serial
    return solve(
        kind, C, D, q, N, A, X0, b, t_cap, ok, pull, float(gap_tol), limit, UNBOUNDED_LIMIT, tau, NEWTON_TOL,
        int(max_iter),
    )


def _pseudo_inverse(f: Factored, i: int, r: int) -> np.ndarray:
    """``Grasp.pseudo_inverse`` of grasp ``i`` (rank ``r``)."""
    return pseudo_inverse_of(f.U[i], f.sv[i], f.Vt[i], r, f.W[i])


def existence_factored(
    f: Factored,
    wrenches: np.ndarray,
    layout: ContactLayout,
    mu: tuple[float, ...],
    mu_t: tuple[float | None, ...],
    A: np.ndarray,
    b: np.ndarray,
    gap_tol: float,
    max_iter: int,
) -> ExistenceArrays:
    """:func:`existence_arrays` of grasps already factored (:func:`factor`, :func:`factor_maps`),
    each with its rows ``A (B, nl, m)``, ``b (B, nl)`` (C-contiguous)."""
    from . import setup_kernels as _setup
    from .constants import PULL
    from .maxdet import scale_of

    m = layout.m
    cones, q, limit = _layout_arrays(layout, mu, mu_t, max_iter)
    margin, answered, iterations, force = _no_answers(f.G.shape[0], m)
    tau = last_tau(float(q.sum() + A.shape[1] + 1), gap_tol)
    for r in np.unique(f.rank):
        idx = np.flatnonzero(f.rank == r)
        X0 = np.empty((idx.size, m))
        scales = np.empty(idx.size)
        ok = np.zeros(idx.size, dtype=bool)
        for j, i in enumerate(idx):
            # Grasp.in_range and particular_force of grasp i, the scale of single.existence_one
            pinv = _pseudo_inverse(f, i, r)
            ok[j] = range_verdict(f.G[i], pinv, f.W[i], wrenches[i])
            x0 = pinv @ wrenches[i]
            scales[j] = scale_of(x0, b[i])
            X0[j] = x0 / scales[j]
        V = np.ascontiguousarray(np.swapaxes(f.Vt[idx, r:, :], 1, 2))  # Grasp.null_space
        bs = b[idx] / scales[:, None]
        codes, v, its = _solve_stack(
            _setup.EXISTENCE, cones.C, cones.D, q, V, A[idx], X0, bs, 1.0 / scales, ok, PULL, gap_tol, limit, tau,
            max_iter,
        )  # fmt: skip
        for j in np.flatnonzero(ok & (codes == 0)):
            i = idx[j]
            t = float(v[j, -1] * scales[j])
            if not t >= -gap_tol * 10 * scales[j]:
                continue
            margin[i] = min(t, 1.0)
            answered[i] = True
            iterations[i] = its[j]
            force[i] = scales[j] * (X0[j] + V[j] @ v[j, :-1])  # as single.existence_one computes it
    return ExistenceArrays(margin, answered, iterations, force)


@dataclass(frozen=True)
class CapacityArrays:
    """Wrench capacity of ``B`` problems: ``capacity (B,)`` (NaN where not answered here),
    ``answered (B,)``, ``iterations (B,)``, ``force (B, m)`` (NaN rows where not answered)."""

    capacity: np.ndarray
    answered: np.ndarray
    iterations: np.ndarray
    force: np.ndarray


def capacity_factored(
    f: Factored,
    directions: np.ndarray,
    bases: np.ndarray,
    layout: ContactLayout,
    mu: tuple[float, ...],
    mu_t: tuple[float | None, ...],
    A: np.ndarray,
    b: np.ndarray,
    gap_tol: float,
    max_iter: int,
) -> CapacityArrays:
    """The largest ``s`` with ``bases + s directions`` (``(B, 6)`` [N, N m]) feasible on grasps
    already factored, each with its rows ``A (B, nl, m)``, ``b (B, nl)``: both phases where the
    primal-dual method answers them, as ``single.capacity_one`` (a direction outside range(G),
    an infeasible or unbounded problem: not answered here)."""
    from . import setup_kernels as _setup
    from .constants import PULL
    from .maxdet import scale_of

    m = layout.m
    cones, q, limit = _layout_arrays(layout, mu, mu_t, max_iter)
    capacity, answered, iterations, force = _no_answers(f.G.shape[0], m)
    tau2 = last_tau(float(q.sum() + A.shape[1]), gap_tol)  # phase II's last tau
    for r in np.unique(f.rank):
        idx = np.flatnonzero(f.rank == r)
        Xb = np.empty((idx.size, m))
        Nd = np.empty((idx.size, m, m - r + 1))
        scales = np.empty(idx.size)
        ok = np.zeros(idx.size, dtype=bool)
        for j, i in enumerate(idx):
            # as single.capacity_one: the direction in range(G), the particular forces, the scale
            pinv = _pseudo_inverse(f, i, r)
            ok[j] = range_verdict(f.G[i], pinv, f.W[i], directions[i])
            xb, xd = pinv @ bases[i], pinv @ directions[i]
            scales[j] = scale_of(xb, xd, b[i])
            Xb[j] = xb / scales[j]
            Nd[j, :, :-1] = f.Vt[i, r:, :].T  # Grasp.null_space
            Nd[j, :, -1] = xd / scales[j]
        bs = b[idx] / scales[:, None]
        codes, v, its = _solve_stack(
            _setup.CAPACITY, cones.C, cones.D, q, Nd, A[idx], Xb, bs, np.ones(idx.size), ok, PULL, gap_tol, limit,
            tau2, max_iter,
        )  # fmt: skip
        for j in np.flatnonzero(ok & (codes == 0)):
            i = idx[j]
            capacity[i] = v[j, -1]
            answered[i] = True
            iterations[i] = its[j]
            force[i] = scales[j] * (Xb[j] + Nd[j] @ v[j])  # as single.capacity_one computes it
    return CapacityArrays(capacity, answered, iterations, force)


def force_closure_arrays(
    P: np.ndarray,
    N: np.ndarray,
    layout: ContactLayout,
    mu: tuple[float, ...],
    mu_t: tuple[float | None, ...],
    gap_tol: float,
    max_iter: int,
) -> ClosureArrays:
    """Force closure of the grasps of positions ``P (B, k, 3)`` [m] and non-zero normals
    ``N (B, k, 3)`` (checked by the caller), contacts of ``layout`` with friction ``mu``,
    ``mu_t``; the native solver's ``gap_tol`` and ``max_iter``."""
    return closure_factored(factor(P, N, layout), layout, mu, mu_t, gap_tol, max_iter)


def closure_factored(
    f: Factored,
    layout: ContactLayout,
    mu: tuple[float, ...],
    mu_t: tuple[float | None, ...],
    gap_tol: float,
    max_iter: int,
) -> ClosureArrays:
    """:func:`force_closure_arrays` of grasps already factored (:func:`factor`,
    :func:`factor_maps`)."""
    from . import setup_kernels as _setup

    rank, Vt = f.rank, f.Vt
    cones, q, limit = _layout_arrays(layout, mu, mu_t, max_iter)
    normal = layout.offsets[:-1] + 2
    margin, answered, iterations, force = _no_answers(f.G.shape[0], layout.m)
    tau = last_tau(float(cones.q.sum()), gap_tol)
    for r in np.unique(rank):
        idx = np.flatnonzero(rank == r)
        V = np.ascontiguousarray(np.swapaxes(Vt[idx, r:, :], 1, 2))  # (b, m, p): Grasp.null_space
        if V.shape[2] < 2:  # no room for a basis of the rest: the general path decides
            continue
        x0, Nz, norm_a = _setup.closure_basis_batch(V, normal)
        ok = norm_a > CLOSURE_NORMALIZATION_RTOL * np.sqrt(normal.size)
        codes, v, its = _solve_stack(
            _setup.CLOSURE, cones.C, cones.D, q, Nz, np.zeros((idx.size, 0, layout.m)), x0, np.zeros((idx.size, 0)),
            np.ones(idx.size), ok, 0.0, gap_tol, limit, tau, max_iter,
        )  # fmt: skip
        for j in np.flatnonzero(ok & (codes == 0)):
            i = idx[j]
            margin[i] = v[j, -1]
            answered[i] = True
            iterations[i] = its[j]
            force[i] = x0[j] + Nz[j] @ v[j, :-1]  # as the general path computes it
    return ClosureArrays(margin, answered, iterations, force, rank)


@dataclass(frozen=True)
class MaxdetArrays:
    """MAXDET forces of ``B`` problems: ``force (B, m)`` (NaN rows where the primal-dual method
    did not converge or the wrench is outside range(G)), ``answered (B,)``, ``iterations (B,)``."""

    force: np.ndarray
    answered: np.ndarray
    iterations: np.ndarray


def maxdet_factored(
    f: Factored,
    wrenches: np.ndarray,
    weights: np.ndarray,
    layout: ContactLayout,
    friction: tuple[tuple[str, float, float | None], ...],
    rows: list[tuple[np.ndarray, np.ndarray]],
) -> MaxdetArrays:
    """``min w.x - ln det P(x)`` s.t. ``G x = F``, ``A x <= b`` on grasps already factored:
    ``wrenches (B, 6)`` [N, N m], weights ``w`` in x-space ``(B, m)``, each problem's rows
    ``(A, b)`` (the arrays of its ``Bounds``: their layout is kept per read-only ``A``). The
    arrays and the method of ``maxdet.solve_problems``, so the same forces, to the bit."""
    from . import maxdet as _maxdet

    B, m = f.G.shape[0], layout.m
    force, answered, iterations = np.full((B, m), np.nan), np.zeros(B, dtype=bool), np.zeros(B, dtype=np.int64)
    L_one = _maxdet._piece_maps(friction)
    for r in np.unique(f.rank):
        shape = _maxdet._grasp_shape(layout.models, int(r))
        n = 4 * shape.k
        groups: dict[int, list] = {}  # by the number of general rows, as solve_problems groups
        splits: dict = {}  # per (A, b) objects: problems of one Bounds share their split
        for i in np.flatnonzero(f.rank == r).tolist():
            pinv = _pseudo_inverse(f, i, r)
            if not range_verdict(f.G[i], pinv, f.W[i], wrenches[i]):
                continue  # the caller's general path says "not in range"
            A, b = rows[i]
            split = splits.get((id(A), id(b)))
            if split is None:
                split = splits[id(A), id(b)] = _maxdet.split_bounds(A, b, shape.index, n)
            groups.setdefault(split[3].shape[0], []).append((i, split, _maxdet.scale_of(pinv @ wrenches[i], b)))
        for members in groups.values():
            k = len(members)
            w = np.zeros((k, n))
            lo, hi = np.empty((k, n)), np.empty((k, n))
            Gr, Fr = np.empty((k, shape.rank, n)), np.empty((k, shape.rank))
            ng = members[0][1][3].shape[0]
            Ag, bg = np.empty((k, ng, n)), np.empty((k, ng))
            for j, (i, (lo_i, hi_i, Ag_i, bg_i), scale) in enumerate(members):
                U = f.U[i][:, :r]  # maxdet.reduced_equality and reduced_wrench of grasp i
                w[j, shape.index] = weights[i] * scale
                Gr[j] = 0.0
                Gr[j][:, shape.index] = U.T @ (f.W[i][:, None] * f.G[i])
                Fr[j] = (U.T @ (f.W[i] * wrenches[i])) / scale
                lo[j], hi[j] = lo_i / scale, hi_i / scale
                Ag[j], bg[j] = Ag_i, bg_i / scale
            L = np.ascontiguousarray(np.broadcast_to(L_one, (k,) + L_one.shape))
            batch = _maxdet.MaxdetBatch(shape, L, w, Gr, Fr, lo, hi, Ag, bg)
            state, its, codes, _ = _maxdet.solve(batch, _maxdet.initial_state(batch, np.zeros((k, n))), "numba")
            for j, (i, _, scale) in enumerate(members):
                if codes[j] == _maxdet.CONVERGED:
                    force[i] = state.x[j, shape.index] * scale
                    answered[i] = True
                    iterations[i] = its[j]
    return MaxdetArrays(force, answered, iterations)
