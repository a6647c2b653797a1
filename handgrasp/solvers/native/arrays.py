"""Force closure of many grasps of one layout on stacked arrays, without ``Grasp`` objects.

``GraspLoop.force_closure`` with ``(B, k, 3)`` arrays comes here (numba installed): the frames
and grasp maps of all grasps at once, one stacked SVD, then per grasp the compiled basis,
barrier and solve of a single question (``setup_kernels``), the grasps in parallel. Every step
is the arithmetic a ``Grasp`` and ``NativeSolver.force_closure`` use, so the margins are theirs
to the bit (``tests/test_grasp_loop.py``). A grasp this path does not answer (its normalization
barely reachable, or the primal-dual method not converging) is marked, and the caller asks the
general path for it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.cones import stack_friction_layout
from ...core.contacts import ContactLayout, contact_frames
from ...core.grasp import RANK_RTOL, grasp_maps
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
    from . import setup_kernels as _setup

    B = P.shape[0]
    _, F = contact_frames(N)
    G = grasp_maps(P, F, layout)
    L = length_scales(P)
    W = np.ones((B, 6))
    W[:, 3:] = (1.0 / L)[:, None]
    U, sv, Vt = np.linalg.svd(W[:, :, None] * G, full_matrices=True)
    first = sv[:, 0]
    rank = np.where(first == 0.0, 0, np.sum(sv > RANK_RTOL * first[:, None], axis=1))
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
