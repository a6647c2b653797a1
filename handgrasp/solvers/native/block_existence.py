"""Compiled existence margin by blocks per contact (numba): ``max t`` s.t. ``G``'s balance as
equalities on the forces, the cone pieces ``s - t >= |u|``, the bound rows ``b - A x - t >= 0``
and the cap ``t <= t_cap``, for bound rows that each read one contact's components (a
contact-force box, a bound on a contact's normal force).

The rows become half-line pieces of their contact's block (``-ln r`` is the arrow barrier with
``q = 1``), the cap a piece on ``t`` alone. The method is ``block_kernels.solve_margin`` with the
cap proof, then the polish of ``block_closure.center_margin`` with the null-space barrier's pull
on the cone pieces: the arithmetic of ``setup_kernels.existence_solve_one`` on the forces
themselves. Importing needs numba; ``AVAILABLE`` says whether it loaded.
"""

from __future__ import annotations

import numpy as np

from .linalg_kernels import AVAILABLE

if AVAILABLE:
    from numba import njit, prange

    from .block_closure import _project, _value, center_margin
    from .block_kernels import DIVERGED, STOP_CAP, inside_margin, reaches_cap, solve_margin

    @njit(cache=True, error_model="numpy")
    def existence_structure(Gl0, tc0, xo0, xd0, off0, dim0, pc0, q0, A, row_contact, offsets, b, t_cap, with_cap):
        """The cone pieces of ``block_kernels.closure_structure`` followed by one half-line piece
        per bound row (``row_contact``: the contact whose components it reads; ``h = b``) and,
        ``with_cap``, the cap (``h = t_cap``): ``Gl, tc, xo, xd, off, dim, pc, q, h``."""
        npc = off0.shape[0]
        nl, m = A.shape
        n = npc + nl + (1 if with_cap else 0)
        Gl = np.zeros((n, 4, 4))
        tc = np.zeros((n, 4))
        xo = np.zeros(n, dtype=np.int64)
        xd = np.zeros(n, dtype=np.int64)
        off = np.empty(n, dtype=np.int64)
        dim = np.ones(n, dtype=np.int64)
        pc = np.zeros(n, dtype=np.int64)
        q = np.ones(n)
        rows = 0
        for j in range(npc):
            Gl[j] = Gl0[j]
            tc[j] = tc0[j]
            xo[j], xd[j], dim[j], pc[j], q[j] = xo0[j], xd0[j], dim0[j], pc0[j], q0[j]
            off[j] = rows
            rows += dim[j]
        h = np.zeros(rows + n - npc)
        for r in range(nl):
            j = npc + r
            c = row_contact[r]
            o = offsets[c]
            xo[j], xd[j], pc[j] = o, offsets[c + 1] - o, c
            for k in range(xd[j]):
                Gl[j, 0, k] = A[r, o + k]
            tc[j, 0] = 1.0
            off[j] = rows
            h[rows] = b[r]
            rows += 1
        if with_cap:
            tc[n - 1, 0] = 1.0
            off[n - 1] = rows
            h[rows] = t_cap
        return Gl, tc, xo, xd, off, dim, pc, q, h

    @njit(cache=True, error_model="numpy")
    def balance_start(Gl, tc, h, off, dim, xo, xd, Vt_r, X0):
        """The equalities ``Vt_r x = Vt_r X0`` of a problem on the particular force ``X0`` (``E``,
        a zero border column ``g``, ``e``) and its start ``v = (X0, t)``, ``t`` one unit below the
        smallest slack, with the method's slack, dual and multiplier arrays ``s, z, y``."""
        r, m = Vt_r.shape
        E = np.empty((r, m))
        e = np.empty(r)
        g = np.zeros(r)
        for i in range(r):
            acc = 0.0
            for c in range(m):
                E[i, c] = Vt_r[i, c]
                acc += Vt_r[i, c] * X0[c]
            e[i] = acc
        v = np.empty(m + 1)
        for c in range(m):
            v[c] = X0[c]
        v[m] = 0.0
        v[m] = inside_margin(Gl, tc, h, off, dim, xo, xd, v, m) - 1.0  # v[m] = 0: the smallest slack
        mc = h.shape[0]
        return E, g, e, v, np.empty(mc), np.empty(mc), np.empty(r)

    @njit(cache=True, error_model="numpy")
    def existence_one(Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A, row_contact, b, t_cap, Vt_r,
                      X0, pull, gap_tol, limit, divergence, tau, newton_tol, max_iter):  # fmt: skip
        """The existence margin of one problem in scaled units (the particular force ``X0``,
        rows ``b`` and cap ``t_cap`` divided by the problem's scale): the equalities
        ``Vt_r x = Vt_r X0``, the start ``(X0, t)`` with ``t`` one unit below the smallest slack,
        the method to the optimum or to a proof of the cap, the point moved onto the equalities,
        then (unless at the cap) the polish at ``tau``. Returns ``(code, v, iterations)``: code 0
        for a margin ``t >= 0`` so found (``v = (x, t)``), 2 for a negative one (``v``: the path's
        last central point, from which :func:`existence_center` goes on for a certificate),
        else 1 (the caller's null-space path then answers)."""
        Gl, tc, xo, xd, off, dim, pc, q, h = existence_structure(
            Gl0, tc0, xo0, xd0, off0, dim0, pc0, q0, A, row_contact, offsets, b, t_cap, True
        )
        m = X0.shape[0]
        E, g, e, v, s, z, y = balance_start(Gl, tc, h, off, dim, xo, xd, Vt_r, X0)
        yv = np.empty(4)
        code, it = solve_margin(
            Gl, tc, xo, xd, off, dim, pc, starts, sizes, h, E, g, e, v, s, z, y, gap_tol, limit, divergence, STOP_CAP
        )
        # a run that ended short of its tolerances (the block systems lose accuracy sooner than
        # the null space's near the optimum) still hands a strictly feasible point to the polish,
        # whose convergence to the central point is what the answer rests on
        if code == DIVERGED or not _project(E, g, e, v):
            return 1, v, it
        at_cap = reaches_cap(Gl, tc, h, off, dim, xo, xd, v, m)
        if at_cap:
            v[m] = t_cap
        if not at_cap:
            if not np.isfinite(_value(Gl, tc, h, off, dim, xo, xd, q, v, tau, m, yv, 0, 0.0)):
                return 1, v, it
            _, ok = center_margin(
                Gl, tc, xo, xd, off, dim, pc, starts, sizes, h, q, E, g, v, tau, newton_tol, max_iter, off0.shape[0],
                pull,
            )  # fmt: skip
            if not ok:
                return 1, v, it
        return (0 if v[m] >= 0.0 else 2), v, it

    @njit(cache=True, error_model="numpy")
    def existence_center(Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A, row_contact, b, t_cap,
                         Vt_r, X0, v, pull, tau, newton_tol, max_iter):  # fmt: skip
        """The existence barrier's central point at ``tau`` from ``v`` (a copy; strictly feasible,
        on the equalities), for a certificate of a "no": ``(converged, v)``."""
        Gl, tc, xo, xd, off, dim, pc, q, h = existence_structure(
            Gl0, tc0, xo0, xd0, off0, dim0, pc0, q0, A, row_contact, offsets, b, t_cap, True
        )
        r, m = Vt_r.shape
        E = np.ascontiguousarray(Vt_r)
        g = np.zeros(r)
        w = v.copy()
        _, ok = center_margin(
            Gl, tc, xo, xd, off, dim, pc, starts, sizes, h, q, E, g, w, tau, newton_tol, max_iter, off0.shape[0], pull
        )
        return ok, w

    @njit(cache=True, error_model="numpy", inline="always")
    def _existence_at(b_, Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A, row_contact, b, t_cap, Vt,
                      rank, X0, ok, pull, gap_tol, limit, divergence, tau, newton_tol, max_iter, codes, out,
                      its):  # fmt: skip
        """Problem ``b_`` of :func:`existence_stack`."""
        if ok[b_]:
            code, v, it = existence_one(
                Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A[b_], row_contact[b_], b[b_],
                t_cap[b_], Vt[b_, : rank[b_]], X0[b_], pull, gap_tol, limit, divergence, tau, newton_tol, max_iter,
            )  # fmt: skip
            codes[b_] = code
            out[b_] = v
            its[b_] = it

    @njit(cache=True, error_model="numpy")
    def existence_stack(Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A, row_contact, b, t_cap, Vt,
                        rank, X0, ok, pull, gap_tol, limit, divergence, tau, newton_tol, max_iter):  # fmt: skip
        """:func:`existence_one` of every problem of a stack with ``ok`` (rows ``A (B, nl, m)``,
        ``row_contact (B, nl)``, scaled ``b (B, nl)``, ``t_cap (B,)``, ``Vt (B, 6, m)``, ranks,
        scaled ``X0 (B, m)``), one after the other: ``codes``, ``v (B, m + 1)``, ``iterations``."""
        B, m = X0.shape
        codes = np.ones(B, dtype=np.int64)
        out = np.full((B, m + 1), np.nan)
        its = np.zeros(B, dtype=np.int64)
        for b_ in range(B):
            _existence_at(b_, Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A, row_contact, b, t_cap,
                          Vt, rank, X0, ok, pull, gap_tol, limit, divergence, tau, newton_tol, max_iter, codes, out,
                          its)  # fmt: skip
        return codes, out, its

    @njit(cache=True, error_model="numpy", parallel=True)
    def existence_stack_parallel(Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A, row_contact, b,
                                 t_cap, Vt, rank, X0, ok, pull, gap_tol, limit, divergence, tau, newton_tol,
                                 max_iter):  # fmt: skip
        """:func:`existence_stack`, the problems in parallel."""
        B, m = X0.shape
        codes = np.ones(B, dtype=np.int64)
        out = np.full((B, m + 1), np.nan)
        its = np.zeros(B, dtype=np.int64)
        for b_ in prange(B):
            _existence_at(b_, Gl0, tc0, xo0, xd0, off0, dim0, pc0, starts, sizes, q0, offsets, A, row_contact, b, t_cap,
                          Vt, rank, X0, ok, pull, gap_tol, limit, divergence, tau, newton_tol, max_iter, codes, out,
                          its)  # fmt: skip
        return codes, out, its
