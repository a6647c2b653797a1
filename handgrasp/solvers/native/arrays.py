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
    return existence_factored(factor(P, N, layout), wrenches, layout, mu, mu_t, bounds, gap_tol, max_iter)


def existence_factored(
    f: Factored,
    wrenches: np.ndarray,
    layout: ContactLayout,
    mu: tuple[float, ...],
    mu_t: tuple[float | None, ...],
    bounds,
    gap_tol: float,
    max_iter: int,
) -> ExistenceArrays:
    """:func:`existence_arrays` of grasps already factored (:func:`factor`, :func:`factor_maps`)."""
    from . import setup_kernels as _setup
    from .constants import PULL
    from .maxdet import scale_of

    B, m = f.G.shape[0], layout.m
    cones = stack_friction_layout(tuple(zip(layout.models, mu, mu_t)))
    q = cones.q.astype(float)
    A0, b0, _ = bounds.inequalities(m)
    A = np.ascontiguousarray(A0)
    margin = np.full(B, np.nan)
    answered = np.zeros(B, dtype=bool)
    iterations = np.zeros(B, dtype=np.int64)
    force = np.full((B, m), np.nan)
    limit = min(PRIMAL_DUAL_MAX_ITER, int(max_iter))
    tau = last_tau(float(q.sum() + A0.shape[0] + 1), gap_tol)
    for r in np.unique(f.rank):
        idx = np.flatnonzero(f.rank == r)
        X0 = np.empty((idx.size, m))
        scales = np.empty(idx.size)
        ok = np.zeros(idx.size, dtype=bool)
        for j, i in enumerate(idx):
            # Grasp.pseudo_inverse, in_range and particular_force of grasp i
            pinv = pseudo_inverse_of(f.U[i], f.sv[i], f.Vt[i], r, f.W[i])
            F = wrenches[i]
            ok[j] = range_verdict(f.G[i], pinv, f.W[i], F)
            x0 = pinv @ F
            scales[j] = scale_of(x0, b0)
            X0[j] = x0 / scales[j]
        V = np.ascontiguousarray(np.swapaxes(f.Vt[idx, r:, :], 1, 2))  # Grasp.null_space
        b = b0[None, :] / scales[:, None]
        solve = _setup.existence_solve_parallel if run_in_parallel(idx.size) else _setup.existence_solve_serial
        codes, v, its = solve(
            cones.C, cones.D, q, V, A, X0, np.ascontiguousarray(b), 1.0 / scales, ok, PULL, float(gap_tol), limit,
            UNBOUNDED_LIMIT, tau, NEWTON_TOL, int(max_iter),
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

    B = f.G.shape[0]
    rank, Vt = f.rank, f.Vt
    cones = stack_friction_layout(tuple(zip(layout.models, mu, mu_t)))
    normal = layout.offsets[:-1] + 2
    margin = np.full(B, np.nan)
    answered = np.zeros(B, dtype=bool)
    iterations = np.zeros(B, dtype=np.int64)
    force = np.full((B, layout.m), np.nan)
    limit = min(PRIMAL_DUAL_MAX_ITER, int(max_iter))
    tau = last_tau(float(cones.q.sum()), gap_tol)
    q = cones.q.astype(float)
    for r in np.unique(rank):
        idx = np.flatnonzero(rank == r)
        V = np.ascontiguousarray(np.swapaxes(Vt[idx, r:, :], 1, 2))  # (b, m, p): Grasp.null_space
        if V.shape[2] < 2:  # no room for a basis of the rest: the general path decides
            continue
        x0, Nz, norm_a = _setup.closure_basis_batch(V, normal)
        ok = norm_a > CLOSURE_NORMALIZATION_RTOL * np.sqrt(normal.size)
        solve = _setup.closure_solve_parallel if run_in_parallel(idx.size) else _setup.closure_solve_serial
        codes, v, its = solve(
            x0, Nz, cones.C, cones.D, q, ok, float(gap_tol), limit, UNBOUNDED_LIMIT, tau, NEWTON_TOL, int(max_iter)
        )
        for j in np.flatnonzero(ok & (codes == 0)):
            i = idx[j]
            margin[i] = v[j, -1]
            answered[i] = True
            iterations[i] = its[j]
            force[i] = x0[j] + Nz[j] @ v[j, :-1]  # as the general path computes it
    return ClosureArrays(margin, answered, iterations, force, rank)
