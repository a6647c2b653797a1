"""Compiled primal-dual interior-point method for the margin problems (numba).

A small dense conic program, the form of ECOS and CVXOPT:

    min c.v   s.t.   h - G v = s,   s in K = K_1 x ... x K_n

where each ``K_i`` is a second-order cone ``{(s0, s1): s0 >= |s1|}`` of dimension ``dim_i >= 2``
or the half-line ``s >= 0`` (``dim_i = 1``). Nesterov-Todd scaling, Mehrotra's
predictor-corrector, an infeasible start (slacks pushed inside, duals ``mu0 s^-1``). One
Cholesky factorization of the ``p x p`` matrix ``G^T W^-2 G`` per iteration, two solves.

A run reports whether it converged to tight residuals; it does not classify infeasible or
unbounded programs (it stops with ``DIVERGED`` or ``MAX_ITER``): the caller then answers with
the barrier path, which does. Importing needs numba; ``AVAILABLE`` says whether it loaded.
"""

from __future__ import annotations

import math

import numpy as np

from .constants import PD_ACCEPT_FACTOR, PD_FEASIBILITY_TOL, PD_MIN_STEP, PD_STALL, STEP_FRACTION
from .constants import PD_REFINEMENT_STEPS as REFINEMENT_STEPS
from .constants import PD_REFINEMENT_TOL as REFINEMENT_TOL
from .linalg_kernels import AVAILABLE

#: Outcome codes of :func:`solve_conic`.
CONVERGED, MAX_ITER, NUMERICAL, DIVERGED = 0, 1, 2, 3
#: When :func:`solve_conic` stops: at the optimum; also at a point that proves a margin's cap
#: (``_reaches_cap``); at the first strictly feasible point with a positive margin
#: (``_positive_inside``: all a phase I needs).
STOP_OPTIMUM, STOP_CAP, STOP_POSITIVE = 0, 1, 2

if AVAILABLE:
    from numba import njit, prange

    from .linalg_kernels import cho_solve, factor, soc_step

    @njit(cache=True, error_model="numpy", inline="always")
    def _dot_row(X, a, y, n):
        """``X[a, :n] . y[:n]`` in four interleaved partial sums (independent chains: the sum
        takes a quarter of the latency of one chain; the same order on every call)."""
        n4 = n - n % 4
        t0 = 0.0
        t1 = 0.0
        t2 = 0.0
        t3 = 0.0
        for r in range(0, n4, 4):
            t0 += X[a, r] * y[r]
            t1 += X[a, r + 1] * y[r + 1]
            t2 += X[a, r + 2] * y[r + 2]
            t3 += X[a, r + 3] * y[r + 3]
        for r in range(n4, n):
            t0 += X[a, r] * y[r]
        return (t0 + t1) + (t2 + t3)

    @njit(cache=True, error_model="numpy", inline="always")
    def _soc_det(x, o, d):
        t = x[o] * x[o]
        for k in range(1, d):
            t -= x[o + k] * x[o + k]
        return t

    @njit(cache=True, error_model="numpy")
    def _inside(x, off, dim, n):
        """Smallest cone margin ``x0 - |x1|`` (``x`` for a half-line) over the cones."""
        worst = np.inf
        for i in range(n):
            o, d = off[i], dim[i]
            if d == 1:
                m = x[o]
            else:
                nn = 0.0
                for k in range(1, d):
                    nn += x[o + k] * x[o + k]
                m = x[o] - math.sqrt(nn)
            if m < worst:
                worst = m
        return worst

    @njit(cache=True, error_model="numpy")
    def _max_step(x, dx, off, dim, n):
        """Largest ``alpha`` with ``x + alpha dx`` in the closed cones (``x`` inside)."""
        best = np.inf
        for i in range(n):
            o, d = off[i], dim[i]
            lin = -x[o] / dx[o] if dx[o] < 0.0 else np.inf
            if d == 1:
                if lin < best:
                    best = lin
                continue
            a = dx[o] * dx[o]
            b = x[o] * dx[o]
            c = x[o] * x[o]
            for k in range(1, d):
                a -= dx[o + k] * dx[o + k]
                b -= x[o + k] * dx[o + k]
                c -= x[o + k] * x[o + k]
            alpha = soc_step(a, 2.0 * b, c, lin)
            if alpha < best:
                best = alpha
        return best

    @njit(cache=True, error_model="numpy")
    def _scaling(s, z, off, dim, n, eta, w):
        """Nesterov-Todd scaling of every cone: ``eta`` and the unit hyperbolic vector ``w``
        (``w0^2 - |w1|^2 = 1``) of ``W = eta [[w0, w1^T], [w1, I + w1 w1^T / (1 + w0)]]``;
        a half-line's ``W = eta = sqrt(s / z)``. False when a point left its cone."""
        for i in range(n):
            o, d = off[i], dim[i]
            if d == 1:
                if not (s[o] > 0.0 and z[o] > 0.0):
                    return False
                eta[i] = math.sqrt(s[o] / z[o])
                w[o] = 1.0
                continue
            ss = _soc_det(s, o, d)
            zz = _soc_det(z, o, d)
            if not (ss > 0.0 and zz > 0.0 and s[o] > 0.0 and z[o] > 0.0):
                return False
            sn = math.sqrt(ss)
            zn = math.sqrt(zz)
            dot = 0.0
            for k in range(d):
                dot += (s[o + k] / sn) * (z[o + k] / zn)
            gamma = math.sqrt((1.0 + dot) / 2.0)
            w[o] = (s[o] / sn + z[o] / zn) / (2.0 * gamma)
            for k in range(1, d):
                w[o + k] = (s[o + k] / sn - z[o + k] / zn) / (2.0 * gamma)
            eta[i] = math.sqrt(sn / zn)
        return True

    @njit(cache=True, error_model="numpy", inline="always")
    def _apply(x, out, off, dim, n, eta, w, inverse):
        """``out = W x`` (``inverse``: ``W^-1 x``), cone by cone."""
        for i in range(n):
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

    @njit(cache=True, error_model="numpy", inline="always")
    def _jordan_solve(lam, a, out, off, dim, n):
        """``out`` with ``lam o out = a`` (the Jordan product of each cone)."""
        for i in range(n):
            o, d = off[i], dim[i]
            if d == 1:
                out[o] = a[o] / lam[o]
                continue
            det = _soc_det(lam, o, d)
            dot1 = 0.0
            for k in range(1, d):
                dot1 += lam[o + k] * a[o + k]
            u0 = (lam[o] * a[o] - dot1) / det
            out[o] = u0
            for k in range(1, d):
                out[o + k] = (a[o + k] - u0 * lam[o + k]) / lam[o]

    @njit(cache=True, error_model="numpy", inline="always")
    def _jordan_product(x, y, out, off, dim, n):
        for i in range(n):
            o, d = off[i], dim[i]
            if d == 1:
                out[o] = x[o] * y[o]
                continue
            t = 0.0
            for k in range(d):
                t += x[o + k] * y[o + k]
            out[o] = t
            for k in range(1, d):
                out[o + k] = x[o] * y[o + k] + y[o] * x[o + k]

    @njit(cache=True, error_model="numpy", inline="always")
    def _dual_step(Mt, wr, d, dx, tmp, dz, off, dim, n, eta, w):
        """``dz = W^-1 (M dx + W^-1 rs + d)`` (``tmp`` receives ``W dz``)."""
        p, m = Mt.shape
        for r in range(m):
            tmp[r] = wr[r] + d[r]
        for k in range(p):
            for r in range(m):
                tmp[r] += Mt[k, r] * dx[k]
        _apply(tmp, dz, off, dim, n, eta, w, True)

    @njit(cache=True, error_model="numpy")
    def _reaches_cap(G, h, off, dim, n, v):
        """For a margin program whose last cone is the cap row ``t <= cap`` (``t = v[-1]``):
        does ``v``'s point have every other slack, ``t`` added back, at least the cap? Then
        ``t* = cap`` is proven."""
        m, p = G.shape
        t = v[p - 1]
        own = np.inf
        for i in range(n):
            o, d = off[i], dim[i]
            y0 = h[o]
            for k in range(p):
                y0 -= G[o, k] * v[k]
            if i == n - 1:
                cap = y0 + t
                continue
            nn = 0.0
            for j in range(1, d):
                y = h[o + j]
                for k in range(p):
                    y -= G[o + j, k] * v[k]
                nn += y * y
            own = min(own, y0 + t - math.sqrt(nn))
        return own >= cap

    @njit(cache=True, error_model="numpy")
    def _positive_inside(G, h, off, dim, n, v, tmp):
        """For a margin program (``t = v[-1]``): is ``t > 0`` and the slack ``h - G v``, computed
        afresh from ``v``, strictly inside every cone? Then ``v`` is a strictly feasible point
        with a positive margin."""
        m, p = G.shape
        if not v[p - 1] > 0.0:
            return False
        for r in range(m):
            t = h[r]
            for k in range(p):
                t -= G[r, k] * v[k]
            tmp[r] = t
        return _inside(tmp, off, dim, n) > 0.0

    @njit(cache=True, error_model="numpy")
    def solve_conic(G, h, c, off, dim, v, s, z, tol, max_iter, divergence, stop):
        """The primal-dual method from ``v`` (updated in place; ``s``, ``z`` receive the final
        slacks and duals) until the gap is below ``tol`` relative to ``max(1, |c.v|)`` and the
        residuals below ``PD_FEASIBILITY_TOL`` relative to the data; a run that stops improving
        for ``PD_STALL`` iterations ends with its best iterate (``_best``). Returns (code,
        iterations). ``stop``: ``STOP_CAP``, the last cone is the cap row of a margin
        ``t = v[-1]``, and a point that reaches the cap (``_reaches_cap``) ends the run too;
        ``STOP_POSITIVE``, the first strictly feasible point with ``t > 0`` ends it (from a strictly
        feasible ``v`` every iterate is feasible: the steps keep ``G v + s = h``)."""
        m, p = G.shape
        n = off.shape[0]
        eta = np.empty(n)
        w = np.empty(m)
        Mt = np.empty((p, m))  # (W^-1 G)^T, rows contiguous for the inner products
        Gt = G.T.copy()
        H = np.empty((p, p))
        Lc = np.empty((p, p))
        col = np.empty(m)
        tmp = np.empty(m)
        rx = np.empty(p)
        rs = np.empty(m)
        lam = np.empty(m)
        lam2 = np.empty(m)
        d = np.empty(m)
        rhs = np.empty(m)
        wr = np.empty(m)
        dx = np.empty(p)
        corr = np.empty(p)
        dz = np.empty(m)
        ds = np.empty(m)
        dsa = np.empty(m)
        dza = np.empty(m)
        e = np.zeros(m)
        for i in range(n):
            e[off[i]] = 1.0
        # start: the slacks at v, pushed inside; the duals mu0 s^-1 (centered: s o z = mu0 e)
        for r in range(m):
            t = h[r]
            for k in range(p):
                t -= G[r, k] * v[k]
            s[r] = t
        worst = _inside(s, off, dim, n)
        if not worst > 0.0:
            shift = 1.0 - worst
            for r in range(m):
                s[r] += shift * e[r]
        _jordan_solve(s, e, z, off, dim, n)  # z = s^-1
        hn = 0.0
        for r in range(m):
            hn = max(hn, abs(h[r]))
        cn = 0.0
        for k in range(p):
            cn = max(cn, abs(c[k]))
        nu = float(n)
        best = np.inf
        best_it = 0
        best_v, best_s, best_z = v.copy(), s.copy(), z.copy()
        for it in range(max_iter + 1):
            # residuals: rx = G^T z + c, rs = G v + s - h; the gap s.z
            for k in range(p):
                rx[k] = c[k]
            for r in range(m):
                t = s[r] - h[r]
                for k in range(p):
                    t += G[r, k] * v[k]
                    rx[k] += G[r, k] * z[r]
                rs[r] = t
            gap = 0.0
            for r in range(m):
                gap += s[r] * z[r]
            res_x = 0.0
            for k in range(p):
                res_x = max(res_x, abs(rx[k]))
            res_s = 0.0
            for r in range(m):
                res_s = max(res_s, abs(rs[r]))
            vmax = 0.0
            for k in range(p):
                vmax = max(vmax, abs(v[k]))
            if not (np.isfinite(gap) and np.isfinite(res_x) and np.isfinite(res_s)):
                return _best(v, s, z, best_v, best_s, best_z, best, tol, NUMERICAL, it)
            if vmax > divergence:
                return DIVERGED, it
            # converged: the gap below tol (relative to the objective, as ECOS's reltol) and both
            # residuals below PD_FEASIBILITY_TOL (relative to the data); merit <= 1
            merit = max(
                gap / (tol * max(1.0, abs(pcost(c, v, p)))),
                res_x / (PD_FEASIBILITY_TOL * (1.0 + cn)),
                res_s / (PD_FEASIBILITY_TOL * (1.0 + hn)),
            )
            if merit <= 1.0 or (stop == STOP_CAP and _reaches_cap(G, h, off, dim, n, v)):
                return CONVERGED, it
            if stop == STOP_POSITIVE and _positive_inside(G, h, off, dim, n, v, tmp):
                return CONVERGED, it
            if merit < best:
                best = merit
                best_it = it
                best_v[:] = v
                best_s[:] = s
                best_z[:] = z
            if it == max_iter or it - best_it >= PD_STALL:
                return _best(v, s, z, best_v, best_s, best_z, best, tol, MAX_ITER, it)
            mu = gap / nu
            if not _scaling(s, z, off, dim, n, eta, w):
                return _best(v, s, z, best_v, best_s, best_z, best, tol, NUMERICAL, it)
            _apply(z, lam, off, dim, n, eta, w, False)  # lam = W z = W^-1 s
            # H = (W^-1 G)^T (W^-1 G)
            for k in range(p):
                _apply(Gt[k], Mt[k], off, dim, n, eta, w, True)
            for a in range(p):
                for b in range(a + 1):
                    t = _dot_row(Mt, a, Mt[b], m)
                    H[a, b] = t
                    H[b, a] = t
            if not factor(H, p, Lc):
                return NUMERICAL, it
            _apply(rs, wr, off, dim, n, eta, w, True)  # W^-1 rs
            _jordan_product(lam, lam, lam2, off, dim, n)
            alpha = 0.0
            sigma = 0.0
            for corrector in range(2):
                # rhs of the linearized complementarity, d = lam \ rhs
                if corrector == 0:
                    for r in range(m):
                        rhs[r] = -lam2[r]
                else:
                    _apply(dsa, tmp, off, dim, n, eta, w, True)  # W^-1 ds_a
                    _apply(dza, col, off, dim, n, eta, w, False)  # W dz_a
                    _jordan_product(tmp, col, rhs, off, dim, n)
                    for r in range(m):
                        rhs[r] = -lam2[r] + sigma * mu * e[r] - rhs[r]
                _jordan_solve(lam, rhs, d, off, dim, n)
                # H dx = -rx - M^T (W^-1 rs + d) by refinement from dx = 0: near the end the
                # scaling spans many decades and one solve of the normal equations loses the
                # dual residual; each round takes the residual of G^T dz = -rx from G itself. A
                # round whose residual is negligible (REFINEMENT_TOL, far below the stopping
                # tolerance) ends the refinement: its dz is already the final dx's
                for k in range(p):
                    dx[k] = 0.0
                final = False
                for refine in range(1 + REFINEMENT_STEPS):
                    _dual_step(Mt, wr, d, dx, tmp, dz, off, dim, n, eta, w)  # as the update will use it
                    # the residual of G^T dz = -rx, from G itself, corrects dx
                    worst = 0.0
                    for k in range(p):
                        corr[k] = -rx[k] - _dot_row(Gt, k, dz, m)
                        worst = max(worst, abs(corr[k]))
                    if refine > 0 and worst <= REFINEMENT_TOL * (1.0 + cn):
                        final = True
                        break
                    cho_solve(Lc, p, corr)
                    for k in range(p):
                        dx[k] += corr[k]
                # ds = -G dx - rs; dz for the final dx
                if not final:
                    _dual_step(Mt, wr, d, dx, tmp, dz, off, dim, n, eta, w)
                for r in range(m):
                    t = -rs[r]
                    for k in range(p):
                        t -= G[r, k] * dx[k]
                    ds[r] = t
                alpha = min(_max_step(s, ds, off, dim, n), _max_step(z, dz, off, dim, n))
                if corrector == 0:
                    a_aff = min(1.0, alpha)
                    gap_aff = 0.0
                    for r in range(m):
                        gap_aff += (s[r] + a_aff * ds[r]) * (z[r] + a_aff * dz[r])
                    sigma = max(0.0, min(1.0, gap_aff / gap)) ** 3
                    for r in range(m):
                        dsa[r] = ds[r]
                        dza[r] = dz[r]
            alpha = min(1.0, STEP_FRACTION * alpha)
            if not alpha > PD_MIN_STEP:
                return _best(v, s, z, best_v, best_s, best_z, best, tol, NUMERICAL, it)
            for k in range(p):
                v[k] += alpha * dx[k]
            for r in range(m):
                s[r] += alpha * ds[r]
                z[r] += alpha * dz[r]
        return _best(v, s, z, best_v, best_s, best_z, best, tol, MAX_ITER, max_iter)

    @njit(cache=True, error_model="numpy", inline="always")
    def pcost(c, v, p):
        t = 0.0
        for k in range(p):
            t += c[k] * v[k]
        return t

    @njit(cache=True, error_model="numpy")
    def _best(v, s, z, best_v, best_s, best_z, best, tol, code, it):
        """The end of a run that did not converge: its best iterate when that one's merit is
        within ``PD_ACCEPT_FACTOR`` of the tolerances (near the optimum the scaling spans so many
        decades that the last steps can lose the dual residual), else the failure ``code``."""
        if best <= PD_ACCEPT_FACTOR:
            v[:] = best_v
            s[:] = best_s
            z[:] = best_z
            return CONVERGED, it
        return code, it

    @njit(cache=True, error_model="numpy")
    def solve_conic_serial(G, h, c, off, dim, v, s, z, tol, max_iter, divergence, stop, codes, iterations):
        """:func:`solve_conic` on every problem of a batch (``G (B, m, p)``, ``h (B, m)``,
        ``v (B, p)``, ...), one after the other."""
        for b in range(v.shape[0]):
            code, it = solve_conic(G[b], h[b], c, off, dim, v[b], s[b], z[b], tol, max_iter, divergence, stop)
            codes[b] = code
            iterations[b] = it

    @njit(cache=True, error_model="numpy", parallel=True)
    def solve_conic_batch(G, h, c, off, dim, v, s, z, tol, max_iter, divergence, stop, codes, iterations):
        """:func:`solve_conic_serial`, the problems in parallel."""
        for b in prange(v.shape[0]):
            code, it = solve_conic(G[b], h[b], c, off, dim, v[b], s[b], z[b], tol, max_iter, divergence, stop)
            codes[b] = code
            iterations[b] = it
