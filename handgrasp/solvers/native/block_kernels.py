"""Compiled force-closure margin on the contact forces themselves, the Newton systems solved by
blocks per contact (numba): the cost of an iteration grows linearly with the contacts.

The margin program of ``margins.py`` parametrizes the forces by the grasp's null space,
``x = x0 + N z``; every cone row then depends on every ``z``, and an iteration costs about
``m^3`` (``m``: force components). Here the variables are ``v = (x, t)`` with the equalities
``E x = e`` (the rows of ``Vt`` that span ``G``'s row space, ``= 0``, and the sum of the normal
components, ``= 1``): a cone piece reads only its contact's components and ``t``, so
``G^T W^-2 G`` is block diagonal (one ``3 x 3`` or ``4 x 4`` block per contact) bordered by the
margin's row and column, and the equalities enter through an ``ne x ne`` Schur complement
(``ne = rank + 1``).

:func:`solve_margin` is the primal-dual interior-point method of ``pd_kernels.solve_conic``
(Nesterov-Todd scaling, Mehrotra's predictor-corrector, an infeasible start, refinement of each
Newton system against ``G`` itself) for ``min -t`` s.t. ``E x = e``, ``h - G v in K``, with
these systems. The polish into the barrier path's central point and the drivers are in
``block_closure``.

A cone piece ``j`` of contact ``c`` is stored as its rows of ``G`` on ``c``'s components
(``Gl[j, a, :dc]``, padded to 4) and on ``t`` (``tc[j, a]``). Importing needs numba;
``AVAILABLE`` says whether it loaded.
"""

from __future__ import annotations

import math

import numpy as np

from .constants import PD_ACCEPT_FACTOR, PD_FEASIBILITY_TOL, PD_MIN_STEP, PD_STALL, STEP_FRACTION
from .constants import PD_REFINEMENT_STEPS as REFINEMENT_STEPS
from .constants import PD_REFINEMENT_TOL as REFINEMENT_TOL
from .linalg_kernels import AVAILABLE

#: Outcome codes and stopping modes, as ``pd_kernels``'.
CONVERGED, MAX_ITER, NUMERICAL, DIVERGED = 0, 1, 2, 3
STOP_OPTIMUM, STOP_CAP, STOP_POSITIVE = 0, 1, 2

if AVAILABLE:
    from numba import njit

    from .linalg_kernels import cho_solve, factor
    from .pd_kernels import _half_lines, _inside, _jordan_product, _jordan_solve, _max_step, _scaling

    # ------------------------------------------------------------------ the structure
    @njit(cache=True, error_model="numpy")
    def closure_structure(C, D, q, owner, offsets):
        """The pieces of the stacked cones (``C (np, m)``, ``D (np, 3, m)``, ``q``, ``owner``:
        each piece's contact; ``offsets (k + 1,)``: the contacts' first components) as rows of
        ``h - G v`` with ``v = (x, t)``: ``s = C x - t``, ``u = D x``. Returns ``Gl (np, 4, 4)``,
        ``tc (np, 4)``, ``xo (np,)`` (the first component of the piece's contact), ``xd (np,)``
        (its number of components), ``off``, ``dim`` (the cones' rows in ``s``), ``pc`` (the
        piece's contact), and the contacts' blocks ``starts (k,)``, ``sizes (k,)``."""
        npc = C.shape[0]
        k = offsets.shape[0] - 1
        Gl = np.zeros((npc, 4, 4))
        tc = np.zeros((npc, 4))
        xo = np.empty(npc, dtype=np.int64)
        xd = np.empty(npc, dtype=np.int64)
        off = np.empty(npc, dtype=np.int64)
        dim = np.empty(npc, dtype=np.int64)
        pc = np.empty(npc, dtype=np.int64)
        starts = np.empty(k, dtype=np.int64)
        sizes = np.empty(k, dtype=np.int64)
        for c in range(k):
            starts[c] = offsets[c]
            sizes[c] = offsets[c + 1] - offsets[c]
        rows = 0
        for j in range(npc):
            c = owner[j]
            o = offsets[c]
            d = offsets[c + 1] - o
            pc[j] = c
            xo[j] = o
            xd[j] = d
            dim[j] = int(q[j])
            off[j] = rows
            rows += dim[j]
            for b in range(d):
                Gl[j, 0, b] = -C[j, o + b]
                for a in range(dim[j] - 1):
                    Gl[j, a + 1, b] = -D[j, a, o + b]
            tc[j, 0] = 1.0
        return Gl, tc, xo, xd, off, dim, pc, starts, sizes

    # ------------------------------------------------------------------ sparse products
    @njit(cache=True, error_model="numpy", inline="always")
    def _g_times(Gl, tc, xo, xd, off, dim, v, m, out):
        """``out = G v`` (``v = (x, t)``, ``t = v[m]``)."""
        t = v[m]
        for j in range(off.shape[0]):
            o, d, xs = off[j], xd[j], xo[j]
            for a in range(dim[j]):
                acc = tc[j, a] * t
                for b in range(d):
                    acc += Gl[j, a, b] * v[xs + b]
                out[o + a] = acc

    @njit(cache=True, error_model="numpy", inline="always")
    def _gt_times(Gl, tc, xo, xd, off, dim, z, m, out):
        """``out = G^T z`` (length ``m + 1``)."""
        for i in range(m + 1):
            out[i] = 0.0
        for j in range(off.shape[0]):
            o, d, xs = off[j], xd[j], xo[j]
            for a in range(dim[j]):
                za = z[o + a]
                out[m] += tc[j, a] * za
                for b in range(d):
                    out[xs + b] += Gl[j, a, b] * za

    @njit(cache=True, error_model="numpy", inline="always")
    def _w_all(x, out, off, dim, eta, w, inverse):
        """``out = W x`` (``inverse``: ``W^-1 x``) of every cone, written out in one loop (a call
        per cone costs more than a half-line's division); the arithmetic of ``pd_kernels._apply``."""
        for i in range(off.shape[0]):
            o, d = off[i], dim[i]
            if d == 1:
                out[o] = x[o] / eta[i] if inverse else x[o] * eta[i]
                continue
            sign = -1.0 if inverse else 1.0
            scale = 1.0 / eta[i] if inverse else eta[i]
            w0 = w[o]
            dot1 = 0.0
            for k in range(1, d):
                dot1 += w[o + k] * x[o + k]
            out[o] = scale * (w0 * x[o] + sign * dot1)
            f = sign * x[o] + dot1 / (1.0 + w0)
            for k in range(1, d):
                out[o + k] = scale * (x[o + k] + f * w[o + k])

    # ------------------------------------------------------------------ the block systems
    # The Newton systems [[Hb, hx, E^T], [hx^T, htt, 0], [E, 0, 0]] (dx, dt, dy) = (r1x, r1t, r3):
    # Hb is block diagonal and positive definite, but the bordered matrix is singular along
    # (dx_n = dt / mu, the rest 0), which the normalization row excludes. So only the blocks are
    # factored; the equalities' Schur complement S = E Hb^-1 E^T (positive definite) and then
    # a scalar for dt, kappa = htt - hx^T Hb^-1 hx + b^T S^-1 b (b = E Hb^-1 hx), close it.
    @njit(cache=True, error_model="numpy")
    def system_arrays(k, m, ne):
        """Work arrays of the Newton systems of ``k`` contact blocks, ``m`` components and ``ne``
        equalities: ``Hb, Lb (k, 4, 4)``, ``hx, wx (m,)``, ``cols (ne, m)``, ``S, Ls (ne, ne)``,
        ``b, Sb (ne,)``, ``wk (m,)`` (the arguments of :func:`_factor_blocks` and
        :func:`_factor_kkt`)."""
        return (
            np.empty((k, 4, 4)), np.empty((k, 4, 4)), np.empty(m), np.empty(m), np.empty((ne, m)),
            np.empty((ne, ne)), np.empty((ne, ne)), np.empty(ne), np.empty(ne), np.empty(m),
        )  # fmt: skip

    @njit(cache=True, error_model="numpy", inline="always")
    def zero_blocks(Hb, hx):
        """``Hb`` and the border ``hx`` set to zero before an assembly."""
        for c in range(Hb.shape[0]):
            for a in range(4):
                for b in range(4):
                    Hb[c, a, b] = 0.0
        for i in range(hx.shape[0]):
            hx[i] = 0.0

    @njit(cache=True, error_model="numpy", inline="always")
    def mirror_blocks(Hb, sizes, trace):
        """Each block's upper triangle from its assembled lower one; returns ``trace`` plus the
        blocks' diagonals, added in order."""
        for c in range(sizes.shape[0]):
            dc = sizes[c]
            for b1 in range(dc):
                for b2 in range(b1):
                    Hb[c, b2, b1] = Hb[c, b1, b2]
                trace += Hb[c, b1, b1]
        return trace

    @njit(cache=True, error_model="numpy")
    def _factor_blocks(Hb, starts, sizes, Lb, reg):
        """Cholesky factors of the blocks (``Hb[c, :dc, :dc]``, ``reg`` added to the diagonal)
        into ``Lb`` (indexed in place: no views); False when one is not positive definite."""
        for c in range(starts.shape[0]):
            d = sizes[c]
            for a in range(d):
                Hb[c, a, a] += reg
            for j in range(d):
                dd = Hb[c, j, j]
                for r in range(j):
                    dd -= Lb[c, j, r] * Lb[c, j, r]
                if not dd > 0.0:
                    return False
                dd = math.sqrt(dd)
                Lb[c, j, j] = dd
                for i in range(j + 1, d):
                    t = Hb[c, i, j]
                    for r in range(j):
                        t -= Lb[c, i, r] * Lb[c, j, r]
                    Lb[c, i, j] = t / dd
        return True

    @njit(cache=True, error_model="numpy", inline="always")
    def _blocks_solve(Lb, starts, sizes, x):
        """``x <- Hb^-1 x`` (length ``m``) by the blocks' factors."""
        for c in range(starts.shape[0]):
            o, d = starts[c], sizes[c]
            for i in range(d):
                t = x[o + i]
                for r in range(i):
                    t -= Lb[c, i, r] * x[o + r]
                x[o + i] = t / Lb[c, i, i]
            for i in range(d - 1, -1, -1):
                t = x[o + i]
                for r in range(i + 1, d):
                    t -= Lb[c, r, i] * x[o + r]
                x[o + i] = t / Lb[c, i, i]

    @njit(cache=True, error_model="numpy", inline="always")
    def _h_times(Hb, hx, htt, starts, sizes, v, m, out):
        """``out = [[Hb, hx], [hx^T, htt]] v`` (length ``m + 1``)."""
        t = v[m]
        acc_t = htt * t
        for c in range(starts.shape[0]):
            o, d = starts[c], sizes[c]
            for a in range(d):
                acc = hx[o + a] * t
                for b in range(d):
                    acc += Hb[c, a, b] * v[o + b]
                out[o + a] = acc
                acc_t += hx[o + a] * v[o + a]
        out[m] = acc_t

    @njit(cache=True, error_model="numpy")
    def _factor_kkt(Lb, starts, sizes, hx, htt, E, g, wx, cols, S, Ls, b, Sb, wk):
        """The factors of the Newton system after :func:`_factor_blocks` (``g``: the border's
        column in the equalities, ``E x + g t = e``): ``wx = Hb^-1 hx``, ``cols[i] = Hb^-1 E_i``,
        ``S = E Hb^-1 E^T`` and its factor ``Ls``, ``b = E wx - g``, ``Sb = S^-1 b``. Returns
        ``kappa = htt - hx^T wx + b^T Sb`` (0 when ``S`` or the scalar is not positive)."""
        ne, m = E.shape
        for r in range(m):
            wx[r] = hx[r]
        _blocks_solve(Lb, starts, sizes, wx)
        for i in range(ne):
            for r in range(m):
                wk[r] = E[i, r]
            _blocks_solve(Lb, starts, sizes, wk)
            for r in range(m):
                cols[i, r] = wk[r]
        for i in range(ne):
            acc = 0.0
            for r in range(m):
                acc += E[i, r] * wx[r]
            b[i] = acc - g[i]
            Sb[i] = acc - g[i]
            for j in range(i + 1):
                acc = 0.0
                for r in range(m):
                    acc += E[j, r] * cols[i, r]
                S[i, j] = acc
                S[j, i] = acc
        if not factor(S, ne, Ls):
            return 0.0
        cho_solve(Ls, ne, Sb)
        kappa = htt
        for r in range(m):
            kappa -= hx[r] * wx[r]
        for i in range(ne):
            kappa += b[i] * Sb[i]
        return kappa if kappa > 0.0 else 0.0

    @njit(cache=True, error_model="numpy", inline="always")
    def _kkt_solve(Lb, starts, sizes, hx, wx, E, cols, Ls, Sb, kappa, r1, r3, m, dv, dy):
        """The Newton system for ``(r1 = (r1x, r1t), r3)`` by the factors of :func:`_factor_kkt`:
        ``dv = (dx, dt)``, ``dy``."""
        ne = E.shape[0]
        for r in range(m):
            dv[r] = r1[r]
        _blocks_solve(Lb, starts, sizes, dv)  # ax = Hb^-1 r1x
        rho_t = r1[m]
        for r in range(m):
            rho_t -= hx[r] * dv[r]
        for i in range(ne):
            acc = r3[i]
            for r in range(m):
                acc -= E[i, r] * dv[r]
            dy[i] = acc  # rho_y
        # with c = g - E wx = -b: [[htt - hx^T wx, c^T], [c, -S]] (dt, dy) = (rho_t, rho_y), so
        # dt = (rho_t - b^T S^-1 rho_y) / kappa and dy = -S^-1 (rho_y + b dt)
        acc = rho_t
        for i in range(ne):
            acc -= Sb[i] * dy[i]
        dt = acc / kappa
        cho_solve(Ls, ne, dy)  # S^-1 rho_y
        for i in range(ne):
            dy[i] = -(dy[i] + Sb[i] * dt)  # dy = -S^-1 (rho_y + b dt)
        for r in range(m):
            dv[r] -= wx[r] * dt
        for i in range(ne):
            yi = dy[i]
            for r in range(m):
                dv[r] -= yi * cols[i, r]
        dv[m] = dt

    @njit(cache=True, error_model="numpy")
    def _assemble(Gl, tc, xo, xd, off, dim, pc, sizes, eta, w, Hb, hx, Q, col):
        """``H = G^T W^-2 G`` by blocks: each piece's rows scaled by ``W^-1`` (``Q``), on its
        contact's block of ``Hb``, its border ``hx`` and the corner, returned."""
        n = off.shape[0]
        zero_blocks(Hb, hx)
        htt = 0.0
        for j in range(n):
            o, dj, dc, xs = off[j], dim[j], xd[j], xo[j]
            if dj == 1:  # a half-line: W^-1 = 1 / eta
                inv = 1.0 / eta[j]
                for b in range(dc):
                    Q[0, b] = Gl[j, 0, b] * inv
                Q[0, dc] = tc[j, 0] * inv
            else:  # W^-1 of each column (pd_kernels._apply's arithmetic, written out)
                scale = 1.0 / eta[j]
                w0 = w[o]
                for b in range(dc + 1):
                    for a in range(dj):
                        col[a] = Gl[j, a, b] if b < dc else tc[j, a]
                    dot1 = 0.0
                    for a in range(1, dj):
                        dot1 += w[o + a] * col[a]
                    Q[0, b] = scale * (w0 * col[0] - dot1)
                    f = -col[0] + dot1 / (1.0 + w0)
                    for a in range(1, dj):
                        Q[a, b] = scale * (col[a] + f * w[o + a])
            cb = pc[j]
            for b1 in range(dc):
                for b2 in range(b1 + 1):
                    acc = 0.0
                    for a in range(dj):
                        acc += Q[a, b1] * Q[a, b2]
                    Hb[cb, b1, b2] += acc
                acc = 0.0
                for a in range(dj):
                    acc += Q[a, b1] * Q[a, dc]
                hx[xs + b1] += acc
            acc = 0.0
            for a in range(dj):
                acc += Q[a, dc] * Q[a, dc]
            htt += acc
        mirror_blocks(Hb, sizes, 0.0)
        return htt

    @njit(cache=True, error_model="numpy", inline="always")
    def _piece(Gl, tc, h, off, dim, xo, xd, j, v, m, yv):
        """``yv = (s, u1, u2, u3)`` of piece ``j`` at ``v`` (``h - G v``; zeros past its rows)."""
        o, dj, dc, xs = off[j], dim[j], xd[j], xo[j]
        for a in range(4):
            yv[a] = 0.0
        for a in range(dj):
            acc = tc[j, a] * v[m]
            for b in range(dc):
                acc += Gl[j, a, b] * v[xs + b]
            yv[a] = h[o + a] - acc

    @njit(cache=True, error_model="numpy")
    def reaches_cap(Gl, tc, h, off, dim, xo, xd, v, m):
        """For a margin whose last piece is the cap row ``t <= cap`` (``h`` of that row): does
        ``v``'s point have every other slack, ``t`` added back, at least the cap
        (``pd_kernels._reaches_cap``)? Then ``t* = cap`` is proven."""
        n = off.shape[0]
        yv = np.empty(4)
        own = np.inf
        for j in range(n - 1):
            _piece(Gl, tc, h, off, dim, xo, xd, j, v, m, yv)
            own = min(own, yv[0] + v[m] - math.sqrt(yv[1] * yv[1] + yv[2] * yv[2] + yv[3] * yv[3]))
        return own >= h[off[n - 1]]

    @njit(cache=True, error_model="numpy")
    def inside_margin(Gl, tc, h, off, dim, xo, xd, v, m):
        """The smallest piece margin ``s - |u|`` of the slacks ``h - G v`` computed afresh."""
        yv = np.empty(4)
        worst = np.inf
        for j in range(off.shape[0]):
            _piece(Gl, tc, h, off, dim, xo, xd, j, v, m, yv)
            worst = min(worst, yv[0] - math.sqrt(yv[1] * yv[1] + yv[2] * yv[2] + yv[3] * yv[3]))
        return worst

    # ------------------------------------------------------------------ the primal-dual method
    @njit(cache=True, error_model="numpy")
    def solve_margin(Gl, tc, xo, xd, off, dim, pc, starts, sizes, h, E, g, e, v, s, z, y, tol, max_iter, divergence,
                     stop):  # fmt: skip
        """``min -t`` s.t. ``E x = e``, ``h - G v in K`` from ``v = (x, t)`` (updated in place;
        ``s``, ``z``, ``y`` receive the slacks and the duals), stopping as
        ``pd_kernels.solve_conic`` (the gap below ``tol`` relative to ``max(1, |t|)``, the
        residuals, equalities included, below ``PD_FEASIBILITY_TOL`` relative to the data; the
        best iterate of a stalled run). ``g``: the border's column in the equalities
        (``E x + g t = e``; zeros for a margin). ``stop`` as ``pd_kernels.solve_conic``'s:
        ``STOP_CAP``, the last piece is the cap row ``t <= cap``, and a point that proves
        ``t* = cap`` (:func:`reaches_cap`) ends the run too; ``STOP_POSITIVE``, the first point
        with ``t > 0`` and every fresh slack strictly inside ends it. Returns (code,
        iterations)."""
        ne, m = E.shape
        p = m + 1
        n = off.shape[0]
        ns = _half_lines(dim, n)  # the half-lines that end the list (pd_kernels' loops)
        mc = h.shape[0]
        k = starts.shape[0]
        eta = np.empty(n)
        w = np.empty(mc)
        Hb, Lb, hx, wx, cols, S, Ls, bE, Sb, wk = system_arrays(k, m, ne)
        Q = np.empty((4, 5))
        col = np.empty(4)
        rx = np.empty(p)
        ry = np.empty(ne)
        rs = np.empty(mc)
        lam = np.empty(mc)
        lam2 = np.empty(mc)
        d = np.empty(mc)
        rhs = np.empty(mc)
        wr = np.empty(mc)
        tmp = np.empty(mc)
        tmp2 = np.empty(mc)
        gdv = np.empty(mc)
        dv = np.empty(p)
        dy = np.empty(ne)
        e1 = np.empty(p)
        e3 = np.empty(ne)
        cv = np.empty(p)
        cy = np.empty(ne)
        gtz = np.empty(p)
        dz = np.empty(mc)
        c0 = np.empty(mc)
        ds = np.empty(mc)
        dsa = np.empty(mc)
        dza = np.empty(mc)
        unit = np.zeros(mc)
        for i in range(n):
            unit[off[i]] = 1.0
        # start: the slacks at v, pushed inside; the duals s^-1
        _g_times(Gl, tc, xo, xd, off, dim, v, m, s)
        for r in range(mc):
            s[r] = h[r] - s[r]
        worst = _inside(s, off, dim, n, ns)
        if not worst > 0.0:
            shift = 1.0 - worst
            for r in range(mc):
                s[r] += shift * unit[r]
        _jordan_solve(s, unit, z, off, dim, n, ns)
        for i in range(ne):
            y[i] = 0.0
        hn = 0.0
        for r in range(mc):
            hn = max(hn, abs(h[r]))
        en = 0.0
        for i in range(ne):
            en = max(en, abs(e[i]))
        cn = 1.0
        nu = float(n)
        best = np.inf
        best_it = 0
        best_v, best_s, best_z, best_y = v.copy(), s.copy(), z.copy(), y.copy()
        for it in range(max_iter + 1):
            # residuals: rx = c + G^T z + E'^T y, ry = E x - e, rs = G v + s - h
            _gt_times(Gl, tc, xo, xd, off, dim, z, m, rx)
            rx[m] -= 1.0
            for i in range(ne):
                acc = g[i] * v[m] - e[i]
                yi = y[i]
                rx[m] += g[i] * yi
                for r in range(m):
                    acc += E[i, r] * v[r]
                    rx[r] += E[i, r] * yi
                ry[i] = acc
            _g_times(Gl, tc, xo, xd, off, dim, v, m, rs)
            for r in range(mc):
                rs[r] += s[r] - h[r]
            gap = 0.0
            for r in range(mc):
                gap += s[r] * z[r]
            res_x = 0.0
            for i in range(p):
                res_x = max(res_x, abs(rx[i]))
            res_s = 0.0
            for r in range(mc):
                res_s = max(res_s, abs(rs[r]))
            res_y = 0.0
            for i in range(ne):
                res_y = max(res_y, abs(ry[i]))
            vmax = 0.0
            for i in range(p):
                vmax = max(vmax, abs(v[i]))
            if not (np.isfinite(gap) and np.isfinite(res_x) and np.isfinite(res_s) and np.isfinite(res_y)):
                return _best(v, s, z, y, best_v, best_s, best_z, best_y, best, NUMERICAL, it)
            if vmax > divergence:
                return DIVERGED, it
            merit = max(
                gap / (tol * max(1.0, abs(v[m]))),
                res_x / (PD_FEASIBILITY_TOL * (1.0 + cn)),
                res_s / (PD_FEASIBILITY_TOL * (1.0 + hn)),
                res_y / (PD_FEASIBILITY_TOL * (1.0 + en)),
            )
            if merit <= 1.0 or (stop == STOP_CAP and reaches_cap(Gl, tc, h, off, dim, xo, xd, v, m)):
                return CONVERGED, it
            if stop == STOP_POSITIVE and v[m] > 0.0 and inside_margin(Gl, tc, h, off, dim, xo, xd, v, m) > 0.0:
                return CONVERGED, it
            if merit < best:
                best = merit
                best_it = it
                best_v[:] = v
                best_s[:] = s
                best_z[:] = z
                best_y[:] = y
            if it == max_iter or it - best_it >= PD_STALL:
                return _best(v, s, z, y, best_v, best_s, best_z, best_y, best, MAX_ITER, it)
            mu = gap / nu
            if not _scaling(s, z, off, dim, n, ns, eta, w):
                return _best(v, s, z, y, best_v, best_s, best_z, best_y, best, NUMERICAL, it)
            _w_all(z, lam, off, dim, eta, w, False)  # lam = W z
            htt = _assemble(Gl, tc, xo, xd, off, dim, pc, sizes, eta, w, Hb, hx, Q, col)
            if not _factor_blocks(Hb, starts, sizes, Lb, 0.0):
                return _best(v, s, z, y, best_v, best_s, best_z, best_y, best, NUMERICAL, it)
            kappa = _factor_kkt(Lb, starts, sizes, hx, htt, E, g, wx, cols, S, Ls, bE, Sb, wk)
            if not kappa > 0.0:
                return _best(v, s, z, y, best_v, best_s, best_z, best_y, best, NUMERICAL, it)
            _w_all(rs, wr, off, dim, eta, w, True)  # W^-1 rs
            _jordan_product(lam, lam, lam2, off, dim, n, ns)
            alpha = 0.0
            sigma_c = 0.0
            for corrector in range(2):
                if corrector == 0:
                    for r in range(mc):
                        rhs[r] = -lam2[r]
                else:
                    _w_all(dsa, tmp, off, dim, eta, w, True)
                    _w_all(dza, tmp2, off, dim, eta, w, False)
                    _jordan_product(tmp, tmp2, rhs, off, dim, n, ns)
                    for r in range(mc):
                        rhs[r] = -lam2[r] + sigma_c * mu * unit[r] - rhs[r]
                _jordan_solve(lam, rhs, d, off, dim, n, ns)
                # dz = W^-2 G dv + c0 with c0 = W^-1 (W^-1 rs + d): at dv = 0, dz = c0
                for r in range(mc):
                    tmp2[r] = wr[r] + d[r]
                _w_all(tmp2, c0, off, dim, eta, w, True)
                # the Newton system by refinement from (dv, dy) = 0, each round's residual
                # taken from G and E themselves (as pd_kernels.solve_conic refines)
                for i in range(p):
                    dv[i] = 0.0
                for i in range(ne):
                    dy[i] = 0.0
                for r in range(mc):
                    dz[r] = c0[r]
                    gdv[r] = 0.0
                final = False
                for refine in range(1 + REFINEMENT_STEPS):
                    if refine > 0:
                        _dual_step(Gl, tc, xo, xd, off, dim, eta, w, c0, dv, m, gdv, tmp, dz)
                    _gt_times(Gl, tc, xo, xd, off, dim, dz, m, gtz)
                    worst = 0.0
                    for i in range(p):
                        e1[i] = -rx[i] - gtz[i]
                    for i in range(ne):
                        acc = -ry[i] - g[i] * dv[m]
                        yi = dy[i]
                        e1[m] -= g[i] * yi
                        for r in range(m):
                            e1[r] -= E[i, r] * yi
                            acc -= E[i, r] * dv[r]
                        e3[i] = acc
                        worst = max(worst, abs(acc))
                    for i in range(p):
                        worst = max(worst, abs(e1[i]))
                    if refine > 0 and worst <= REFINEMENT_TOL * (1.0 + cn):
                        final = True
                        break
                    _kkt_solve(Lb, starts, sizes, hx, wx, E, cols, Ls, Sb, kappa, e1, e3, m, cv, cy)
                    for i in range(p):
                        dv[i] += cv[i]
                    for i in range(ne):
                        dy[i] += cy[i]
                if not final:  # dz and G dv for the final dv (a final round has them)
                    _dual_step(Gl, tc, xo, xd, off, dim, eta, w, c0, dv, m, gdv, tmp, dz)
                for r in range(mc):
                    ds[r] = -rs[r] - gdv[r]
                alpha = min(_max_step(s, ds, off, dim, n, ns), _max_step(z, dz, off, dim, n, ns))
                if corrector == 0:
                    a_aff = min(1.0, alpha)
                    gap_aff = 0.0
                    for r in range(mc):
                        gap_aff += (s[r] + a_aff * ds[r]) * (z[r] + a_aff * dz[r])
                    sigma_c = max(0.0, min(1.0, gap_aff / gap)) ** 3
                    for r in range(mc):
                        dsa[r] = ds[r]
                        dza[r] = dz[r]
            alpha = min(1.0, STEP_FRACTION * alpha)
            if not alpha > PD_MIN_STEP:
                return _best(v, s, z, y, best_v, best_s, best_z, best_y, best, NUMERICAL, it)
            for i in range(p):
                v[i] += alpha * dv[i]
            for i in range(ne):
                y[i] += alpha * dy[i]
            for r in range(mc):
                s[r] += alpha * ds[r]
                z[r] += alpha * dz[r]
        return _best(v, s, z, y, best_v, best_s, best_z, best_y, best, MAX_ITER, max_iter)

    @njit(cache=True, error_model="numpy", inline="always")
    def _dual_step(Gl, tc, xo, xd, off, dim, eta, w, c0, dv, m, gdv, tmp, dz):
        """``gdv = G dv`` and ``dz = W^-2 G dv + c0`` (``tmp``: work)."""
        _g_times(Gl, tc, xo, xd, off, dim, dv, m, gdv)
        _w_all(gdv, tmp, off, dim, eta, w, True)
        _w_all(tmp, dz, off, dim, eta, w, True)
        for r in range(gdv.shape[0]):
            dz[r] += c0[r]

    @njit(cache=True, error_model="numpy")
    def _best(v, s, z, y, best_v, best_s, best_z, best_y, best, code, it):
        """A run that did not converge ends on its best iterate when that one's merit is within
        ``PD_ACCEPT_FACTOR`` of the tolerances (``pd_kernels._best``), else with ``code``."""
        if best <= PD_ACCEPT_FACTOR:
            v[:] = best_v
            s[:] = best_s
            z[:] = best_z
            y[:] = best_y
            return CONVERGED, it
        return code, it
