"""The force-closure margin by blocks per contact, for grasps with many contacts.

On the null space of ``G`` (``pd_kernels``) an iteration of the margin's primal-dual method costs
about ``m^3`` for ``m`` force components; on the forces themselves, with ``G``'s balance and the
normalization as equalities (``block_kernels``), it costs about ``m``, but more per component.
From :data:`~.constants.BLOCK_MIN_COMPONENTS` components on, the single question and the batch
both answer here, by one function, so a grasp's answer is the same alone and in a batch. The
answer is the same margin (the barrier path's central point at the last ``tau``, to the
centering tolerance) and an internal force at it; where the kernel does not converge, the
callers go on with the null-space path.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ...core.cones import CONE_CACHE_SIZE, stack_friction_layout
from ...core.contacts import layout_of
from .constants import BLOCK_MIN_COMPONENTS, NEWTON_TOL, UNBOUNDED_LIMIT, run_in_parallel
from .margins import CLOSURE_NORMALIZATION_RTOL, PRIMAL_DUAL_MAX_ITER, last_tau


def uses_blocks(m: int) -> bool:
    """Whether a grasp of ``m`` force components takes this path (with numba)."""
    return m >= BLOCK_MIN_COMPONENTS


@functools.lru_cache(maxsize=CONE_CACHE_SIZE)
def structure(friction: tuple[tuple[str, float, float | None], ...]) -> tuple:
    """``block_kernels.closure_structure`` of the contacts' ``(model, mu, mu_t)``, its cone
    dimensions ``q`` as floats, and the normal components' indices (kept per layout)."""
    from . import block_kernels as _bk

    cones = stack_friction_layout(friction)
    offsets = np.asarray(layout_of(tuple(f[0] for f in friction)).offsets, dtype=np.int64)
    q = cones.q.astype(float)
    arrays = _bk.closure_structure(cones.C, cones.D, q, cones.contact.astype(np.int64), offsets)
    return arrays, q, offsets[:-1] + 2


def closure_margins(
    Vt: np.ndarray, rank: np.ndarray, friction: tuple, gap_tol: float, max_iter: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Force-closure margins of grasps of one layout from the right singular vectors of their
    balanced maps ``Vt (B, >= 6, m)`` and ranks ``(B,)``: ``codes (B,)`` (0 where answered),
    ``v (B, m + 1)`` (the internal force, then the margin), ``iterations (B,)``."""
    from . import block_closure as _bc

    arrays, q, normal = structure(friction)
    Vt = np.ascontiguousarray(Vt[:, :6])
    solve = _bc.closure_stack_parallel if run_in_parallel(Vt.shape[0]) else _bc.closure_stack
    return solve(
        *arrays, q, Vt, np.asarray(rank, dtype=np.int64), normal, CLOSURE_NORMALIZATION_RTOL * math.sqrt(normal.size),
        float(gap_tol), min(PRIMAL_DUAL_MAX_ITER, int(max_iter)), UNBOUNDED_LIMIT,
        last_tau(float(q.sum()), gap_tol), NEWTON_TOL, int(max_iter),
    )  # fmt: skip
