"""Compiled wrench capacity by blocks per contact (numba): the largest ``s`` with
``base + s direction`` held, on the forces themselves, for bound rows that each read one
contact's components.

Phase I is the existence margin of the base wrench alone (``block_existence``'s pieces, no
cap), stopped at the first strictly feasible point with a positive margin; phase II maximizes
``s``, the border variable that enters the equalities ``Vt_r x - s Vt_r Xd = Vt_r Xb`` and no
piece, from that point, then the polish into the path's central point at ``tau`` with the pull
on the cone pieces: ``setup_kernels.capacity_one``'s method on the forces. Where the base
wrench alone has no strictly feasible force (a capacity that needs ``s`` to move first), the
caller's null-space path answers. Importing needs numba; ``AVAILABLE`` says whether it loaded.
"""

from __future__ import annotations

import numpy as np

from .linalg_kernels import AVAILABLE

if AVAILABLE:
    from numba import njit, prange

    from .block_closure import _project, _value, center_margin
    from .block_existence import balance_start, existence_structure
    from .block_kernels import DIVERGED, STOP_OPTIMUM, STOP_POSITIVE, inside_margin, solve_margin

    @njit(cache=True, error_model="numpy")
    def capacity_one(Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A, row_contact, b, Vt_r, Xb, Xd,
                     pull, gap_tol, limit, divergence, tau, newton_tol, max_iter):  # fmt: skip
        """One capacity problem in scaled units (particular forces ``Xb``, ``Xd`` and rows ``b``
        divided by the problem's scale). Returns ``(code, v, iterations)``: code 0 where both
        phases and the polish succeeded, ``v = (x, s)`` (``s``: the capacity), else 1."""
        Gl, tc, xo, xd, off, dim, pc, q, h = existence_structure(
            Gl0, tc0, xo0, xd0, off0, dim0, pc0, q0, A, row_contact, offsets, b, 0.0, False
        )
        r, m = Vt_r.shape
        # phase I: max t at s = 0 from (Xb, t one unit below the smallest slack)
        E, g, e, v, s, z, y = balance_start(Gl, tc, h, off, dim, xo, xd, Vt_r, Xb)
        yv = np.empty(4)
        code, it1 = solve_margin(
            Gl, tc, xo, xd, off, dim, pc, starts, sizes, h, E, g, e, v, s, z, y, gap_tol, limit, divergence,
            STOP_POSITIVE,
        )  # fmt: skip
        if code == DIVERGED or not _project(E, g, e, v):
            return 1, v, it1
        if not (v[m] > 0.0 and inside_margin(Gl, tc, h, off, dim, xo, xd, v, m) > 0.0):
            return 1, v, it1
        # phase II: the pieces without t, s in the equalities, from (x, 0)
        for j in range(off.shape[0]):
            for a in range(4):
                tc[j, a] = 0.0
        for i in range(r):
            acc = 0.0
            for c in range(m):
                acc += Vt_r[i, c] * Xd[c]
            g[i] = -acc
        v[m] = 0.0
        code, it2 = solve_margin(
            Gl, tc, xo, xd, off, dim, pc, starts, sizes, h, E, g, e, v, s, z, y, gap_tol, limit, divergence,
            STOP_OPTIMUM,
        )  # fmt: skip
        it = it1 + it2
        if code == DIVERGED or not _project(E, g, e, v):
            return 1, v, it
        if not np.isfinite(_value(Gl, tc, h, off, dim, xo, xd, q, v, tau, m, yv, 0, 0.0)):
            return 1, v, it
        _, ok = center_margin(
            Gl, tc, xo, xd, off, dim, pc, starts, sizes, h, q, E, g, v, tau, newton_tol, max_iter, off0.shape[0],
            pull,
        )  # fmt: skip
        if not ok:
            return 1, v, it
        return 0, v, it

    @njit(cache=True, error_model="numpy", inline="always")
    def _capacity_at(i, Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A, row_contact, b, Vt, rank,
                     Xb, Xd, ok, pull, gap_tol, limit, divergence, tau, newton_tol, max_iter, codes, out,
                     its):  # fmt: skip
        """Problem ``i`` of :func:`capacity_stack`."""
        if ok[i]:
            code, v, it = capacity_one(
                Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A[i], row_contact[i], b[i],
                Vt[i, : rank[i]], Xb[i], Xd[i], pull, gap_tol, limit, divergence, tau, newton_tol, max_iter,
            )  # fmt: skip
            codes[i] = code
            out[i] = v
            its[i] = it

    @njit(cache=True, error_model="numpy")
    def capacity_stack(Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A, row_contact, b, Vt, rank, Xb,
                       Xd, ok, pull, gap_tol, limit, divergence, tau, newton_tol, max_iter):  # fmt: skip
        """:func:`capacity_one` of every problem of a stack with ``ok``, one after the other:
        ``codes``, ``v (B, m + 1)``, ``iterations``."""
        B, m = Xb.shape
        codes = np.ones(B, dtype=np.int64)
        out = np.full((B, m + 1), np.nan)
        its = np.zeros(B, dtype=np.int64)
        for i in range(B):
            _capacity_at(i, Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A, row_contact, b, Vt,
                         rank, Xb, Xd, ok, pull, gap_tol, limit, divergence, tau, newton_tol, max_iter, codes, out,
                         its)  # fmt: skip
        return codes, out, its

    @njit(cache=True, error_model="numpy", parallel=True)
    def capacity_stack_parallel(Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A, row_contact, b, Vt,
                                rank, Xb, Xd, ok, pull, gap_tol, limit, divergence, tau, newton_tol,
                                max_iter):  # fmt: skip
        """:func:`capacity_stack`, the problems in parallel."""
        B, m = Xb.shape
        codes = np.ones(B, dtype=np.int64)
        out = np.full((B, m + 1), np.nan)
        its = np.zeros(B, dtype=np.int64)
        for i in prange(B):
            _capacity_at(i, Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A, row_contact, b, Vt,
                         rank, Xb, Xd, ok, pull, gap_tol, limit, divergence, tau, newton_tol, max_iter, codes, out,
                         its)  # fmt: skip
        return codes, out, its
