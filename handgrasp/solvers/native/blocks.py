"""Force closure, existence and the wrench capacity by blocks per contact, for grasps with many
contacts.

On the null space of ``G`` (``pd_kernels``) an iteration of the margin's primal-dual method costs
about ``m^3`` for ``m`` force components; on the forces themselves, with ``G``'s balance and the
normalization as equalities (``block_kernels``), it costs about ``m``, but more per component.
From :data:`~.constants.BLOCK_MIN_COMPONENTS` components on, the single question and the batch
both answer here, by one function, so a grasp's answer is the same alone and in a batch. The
answer is the same margin (the barrier path's central point at the last ``tau``, to the
centering tolerance) and a force at it; where the kernel does not converge, the callers go on
with the null-space path. Existence and the capacity take this path where every bound row reads
one contact's components (:func:`rows_by_contact`): a joint-effort row reads several, and its
dense rows keep the null-space path.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ...core.cones import CONE_CACHE_SIZE, stack_friction_layout
from ...core.contacts import layout_of
from .constants import BLOCK_MIN_COMPONENTS, NEWTON_TOL, PULL, UNBOUNDED_LIMIT, run_in_parallel
from .margins import CLOSURE_NORMALIZATION_RTOL, PRIMAL_DUAL_MAX_ITER, last_tau


def uses_blocks(m: int) -> bool:
    """Whether a grasp of ``m`` force components takes this path (with numba)."""
    return m >= BLOCK_MIN_COMPONENTS


@functools.lru_cache(maxsize=CONE_CACHE_SIZE)
def structure(friction: tuple[tuple[str, float, float | None], ...]) -> tuple:
    """``block_kernels.closure_structure`` of the contacts' ``(model, mu, mu_t)``, its cone
    dimensions ``q`` as floats, the normal components' indices and the contacts' offsets (kept
    per layout)."""
    from . import block_kernels as _bk

    cones = stack_friction_layout(friction)
    offsets = np.asarray(layout_of(tuple(f[0] for f in friction)).offsets, dtype=np.int64)
    q = cones.q.astype(float)
    arrays = _bk.closure_structure(cones.C, cones.D, q, cones.contact.astype(np.int64), offsets)
    return arrays, q, offsets[:-1] + 2, offsets


def closure_margins(
    Vt: np.ndarray, rank: np.ndarray, friction: tuple, gap_tol: float, max_iter: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Force-closure margins of grasps of one layout from the right singular vectors of their
    balanced maps ``Vt (B, >= 6, m)`` and ranks ``(B,)``: ``codes (B,)`` (0 where answered),
    ``v (B, m + 1)`` (the internal force, then the margin), ``iterations (B,)``."""
    from . import block_closure as _bc

    arrays, q, normal, _ = structure(friction)
    Vt = np.ascontiguousarray(Vt[:, :6])
    solve = _bc.closure_stack_parallel if run_in_parallel(Vt.shape[0]) else _bc.closure_stack
    return solve(
        *arrays, q, Vt, np.asarray(rank, dtype=np.int64), normal, CLOSURE_NORMALIZATION_RTOL * math.sqrt(normal.size),
        float(gap_tol), min(PRIMAL_DUAL_MAX_ITER, int(max_iter)), UNBOUNDED_LIMIT,
        last_tau(float(q.sum()), gap_tol), NEWTON_TOL, int(max_iter),
    )  # fmt: skip


def rows_by_contact(A: np.ndarray, offsets: np.ndarray) -> np.ndarray | None:
    """The contact each bound row of ``A (..., nl, m)`` reads (``(..., nl)``; a zero row: 0), or
    None when a row reads the components of two contacts or more."""
    owner = np.searchsorted(offsets, np.arange(offsets[-1]), side="right") - 1
    nonzero = A != 0.0
    first = np.where(nonzero.any(axis=-1), np.argmax(nonzero, axis=-1), 0)
    contact = owner[first]
    if np.any(nonzero & (owner != contact[..., None])):
        return None
    return contact.astype(np.int64)


def existence_margins(
    Vt: np.ndarray,
    rank: np.ndarray,
    friction: tuple,
    A: np.ndarray,
    row_contact: np.ndarray,
    b: np.ndarray,
    t_cap: np.ndarray,
    X0: np.ndarray,
    ok: np.ndarray,
    gap_tol: float,
    max_iter: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Existence margins (scaled units) of problems of one layout where ``ok``: the balanced maps'
    ``Vt (B, >= 6, m)`` and ranks, rows ``A (B, nl, m)`` with :func:`rows_by_contact`'s
    ``row_contact``, scaled ``b (B, nl)``, caps ``t_cap (B,)`` and particular forces
    ``X0 (B, m)``: ``codes (B,)`` (0 for a margin ``t >= 0`` found), ``v (B, m + 1)``,
    ``iterations (B,)``."""
    from . import block_existence as _be

    arrays, q, _, offsets = structure(friction)
    Gl, tc, xo, xd, off, dim, pc, starts, sizes = arrays
    Vt = np.ascontiguousarray(Vt[:, :6])
    solve = _be.existence_stack_parallel if run_in_parallel(Vt.shape[0]) else _be.existence_stack
    return solve(
        Gl, tc, xo, xd, off, dim, pc, starts, sizes, q, offsets, np.ascontiguousarray(A, dtype=float), row_contact,
        np.ascontiguousarray(b, dtype=float), np.asarray(t_cap, dtype=float), Vt, np.asarray(rank, dtype=np.int64),
        np.ascontiguousarray(X0, dtype=float), np.asarray(ok, dtype=bool), PULL, float(gap_tol),
        min(PRIMAL_DUAL_MAX_ITER, int(max_iter)), UNBOUNDED_LIMIT, last_tau(float(q.sum() + A.shape[-2] + 1), gap_tol),
        NEWTON_TOL, int(max_iter),
    )  # fmt: skip


def capacity_margins(
    Vt: np.ndarray,
    rank: np.ndarray,
    friction: tuple,
    A: np.ndarray,
    row_contact: np.ndarray,
    b: np.ndarray,
    Xb: np.ndarray,
    Xd: np.ndarray,
    ok: np.ndarray,
    gap_tol: float,
    max_iter: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Wrench capacities of problems of one layout where ``ok`` (``block_capacity``): the balanced
    maps' ``Vt (B, >= 6, m)`` and ranks, rows ``A (B, nl, m)`` with :func:`rows_by_contact`'s
    ``row_contact``, the scaled ``b (B, nl)`` and particular forces of the base wrench and the
    direction ``Xb``, ``Xd (B, m)``: ``codes (B,)`` (0 where both phases answered),
    ``v (B, m + 1)`` (the scaled force, then the capacity), ``iterations (B,)``."""
    from . import block_capacity as _bcap

    arrays, q, _, offsets = structure(friction)
    Gl, tc, xo, xd, off, dim, pc, starts, sizes = arrays
    Vt = np.ascontiguousarray(Vt[:, :6])
    solve = _bcap.capacity_stack_parallel if run_in_parallel(Vt.shape[0]) else _bcap.capacity_stack
    return solve(
        Gl, tc, xo, xd, off, dim, pc, starts, sizes, q, offsets, np.ascontiguousarray(A, dtype=float), row_contact,
        np.ascontiguousarray(b, dtype=float), Vt, np.asarray(rank, dtype=np.int64),
        np.ascontiguousarray(Xb, dtype=float), np.ascontiguousarray(Xd, dtype=float), np.asarray(ok, dtype=bool), PULL,
        float(gap_tol),
        min(PRIMAL_DUAL_MAX_ITER, int(max_iter)), UNBOUNDED_LIMIT, last_tau(float(q.sum() + A.shape[-2]), gap_tol),
        NEWTON_TOL, int(max_iter),
    )  # fmt: skip


def existence_center(
    friction: tuple,
    A: np.ndarray,
    row_contact: np.ndarray,
    b: np.ndarray,
    t_cap: float,
    Vt_r: np.ndarray,
    X0: np.ndarray,
    v: np.ndarray,
    tau: float,
    max_iter: int,
) -> tuple[bool, np.ndarray]:
    """The central point at ``tau`` of one existence problem's barrier (scaled units, as
    :func:`existence_margins`) from its strictly feasible ``v = (x, t)``: ``(converged, v)``."""
    from . import block_existence as _be

    arrays, q, _, offsets = structure(friction)
    Gl, tc, xo, xd, off, dim, pc, starts, sizes = arrays
    return _be.existence_center(
        Gl, tc, xo, xd, off, dim, pc, starts, sizes, q, offsets, np.ascontiguousarray(A, dtype=float), row_contact,
        np.ascontiguousarray(b, dtype=float), float(t_cap), np.ascontiguousarray(Vt_r), np.ascontiguousarray(X0),
        np.ascontiguousarray(v), PULL, float(tau), 1e-16, int(max_iter),
    )  # fmt: skip
