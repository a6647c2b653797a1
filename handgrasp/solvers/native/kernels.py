"""Compiled kernels (numba) of the native solver: the MAXDET primal-dual method of
``_maxdet.py`` and the barrier centering of ``native._newton_center``, one problem per loop
iteration, problems in parallel.

The arithmetic is that of ``_maxdet.solve_numpy`` written out with loops (Cholesky instead of
LU for the small symmetric systems), so both give the same iterates up to rounding. Importing
this module needs numba (``pip install handgrasp[fast]``); ``AVAILABLE`` says whether it loaded.
"""

from __future__ import annotations

import math

import numpy as np

try:
    import numba
    from numba import njit, prange

    AVAILABLE = True
except ImportError:  # pragma: no cover - the NumPy path is used instead
    AVAILABLE = False

#: Below this many problems the batch kernels run serially: waking worker threads costs more
#: than it saves (and on a loaded machine a woken thread may wait a whole time slice).
PARALLEL_MIN = 64

# keep in step with _maxdet.py
CONVERGED, MAX_ITER, DIVERGED, NUMERICAL = 0, 1, 2, 3


if AVAILABLE:

    @njit(cache=True, error_model="numpy", inline="always")
    def _cholesky(M, n):
        """In-place lower Cholesky factor of ``M[:n, :n]``; False when not positive definite."""
        for j in range(n):
            d = M[j, j]
            for p in range(j):
                d -= M[j, p] * M[j, p]
            if not d > 0.0:
                return False
            d = math.sqrt(d)
            M[j, j] = d
            for i in range(j + 1, n):
                v = M[i, j]
                for p in range(j):
                    v -= M[i, p] * M[j, p]
                M[i, j] = v / d
        return True

    @njit(cache=True, error_model="numpy", inline="always")
    def _factor(M, n, work):
        """Cholesky of ``M`` into ``work``, with a diagonal shift on failure."""
        for i in range(n):
            for j in range(n):
                work[i, j] = M[i, j]
        if _cholesky(work, n):
            return True
        trace = 0.0
        for i in range(n):
            trace += abs(M[i, i])
        shift = 1e-13 * max(trace / n, 1e-300)
        for _ in range(8):
            for i in range(n):
                for j in range(n):
                    work[i, j] = M[i, j]
                work[i, i] += shift
            if _cholesky(work, n):
                return True
            shift *= 100.0
        return False

    @njit(cache=True, error_model="numpy", inline="always")
    def _cho_solve(Lc, n, v):
        """Solve ``L L^T y = v`` in place (``v`` of length n)."""
        for i in range(n):
            t = v[i]
            for p in range(i):
                t -= Lc[i, p] * v[p]
            v[i] = t / Lc[i, i]
        for i in range(n - 1, -1, -1):
            t = v[i]
            for p in range(i + 1, n):
                t -= Lc[p, i] * v[p]
            v[i] = t / Lc[i, i]

    @njit(cache=True, error_model="numpy", inline="always")
    def _forward(Lc, n, v):
        """``v <- L^-1 v``."""
        for i in range(n):
            t = v[i]
            for p in range(i):
                t -= Lc[i, p] * v[p]
            v[i] = t / Lc[i, i]

    @njit(cache=True, error_model="numpy", inline="always")
    def _backward(Lc, n, v):
        """``v <- L^-T v``."""
        for i in range(n - 1, -1, -1):
            t = v[i]
            for p in range(i + 1, n):
                t -= Lc[p, i] * v[p]
            v[i] = t / Lc[i, i]

    @njit(cache=True, error_model="numpy")
    def _cone_alpha(y, dy, q, npc):
        """Largest step keeping every piece strictly inside its cone (``_maxdet._cone_step``)."""
        best = np.inf
        for j in range(npc):
            s = y[j, 0]
            ds = dy[j, 0]
            lin = -s / ds if ds < 0.0 else np.inf
            if q[j] == 1.0:
                if lin < best:
                    best = lin
                continue
            a = ds * ds
            b = s * ds
            c = s * s
            for t in range(1, 4):
                a -= dy[j, t] * dy[j, t]
                b -= y[j, t] * dy[j, t]
                c -= y[j, t] * y[j, t]
            b *= 2.0
            disc = math.sqrt(max(b * b - 4.0 * a * c, 0.0))
            qroot = -0.5 * (b + math.copysign(disc, b))
            r1 = c / qroot if qroot != 0.0 else np.inf
            r2 = qroot / a if a != 0.0 else np.inf
            if not r1 > 0.0:
                r1 = np.inf
            if not r2 > 0.0:
                r2 = np.inf
            alpha = min(r1, r2, lin)
            if alpha < best:
                best = alpha
        return best

    @njit(cache=True, error_model="numpy")
    def _ratio(s, ds, fin, n):
        best = np.inf
        for i in range(n):
            if fin[i] > 0.0 and ds[i] < 0.0:
                v = -s[i] / ds[i]
                if v < best:
                    best = v
        return best

    @njit(cache=True, error_model="numpy")
    def start_one(L, q, pc, pad, w, lo, hi, Ag, bg, x, nu, s_hi, z_hi, s_lo, z_lo, s_g, z_g, mode, warm_floor):
        """The starting point (``_maxdet.start``): 0 cold, 1 from ``x``, 2 from the whole state."""
        npc = q.shape[0]
        n = x.shape[0]
        k = n // 4
        ng = bg.shape[0]
        inside = False
        if mode > 0:
            size = 0.0
            finite = True
            for i in range(n):
                if not np.isfinite(x[i]):
                    finite = False
                size = max(size, abs(x[i]))
            inside = finite
            if finite:
                for j in range(npc):
                    c = pc[j]
                    y0 = 0.0
                    uu = 0.0
                    for a in range(4):
                        t = 0.0
                        for b in range(4):
                            t += L[j, a, b] * x[4 * c + b]
                        if a == 0:
                            y0 = t
                        else:
                            uu += t * t
                    margin = y0 if q[j] == 1.0 else y0 - math.sqrt(uu)
                    if not margin > 1e-9 * max(size, 1e-300):
                        inside = False
        if mode == 2 and inside:
            for i in range(n):
                if np.isfinite(hi[i]):
                    s_hi[i] = max(s_hi[i], warm_floor)
                    z_hi[i] = max(z_hi[i], warm_floor)
                else:
                    s_hi[i] = 1.0
                    z_hi[i] = 0.0
                if np.isfinite(lo[i]):
                    s_lo[i] = max(s_lo[i], warm_floor)
                    z_lo[i] = max(z_lo[i], warm_floor)
                else:
                    s_lo[i] = 1.0
                    z_lo[i] = 0.0
            for e in range(ng):
                s_g[e] = max(s_g[e], warm_floor)
                z_g[e] = max(z_g[e], warm_floor)
            return
        if not inside:
            for c in range(k):
                deg = 0.0
                for j in range(npc):
                    if pc[j] == c:
                        deg += q[j]
                wn = w[4 * c + 2]
                x3 = deg / wn if wn > 0.0 else 1.0
                h3 = hi[4 * c + 2]
                l3 = lo[4 * c + 2]
                if np.isfinite(h3) and h3 > 0.0:
                    x3 = min(x3, 0.5 * h3)
                if np.isfinite(l3) and l3 > 0.0:
                    x3 = max(x3, 1.5 * l3)
                for a in range(4):
                    x[4 * c + a] = 0.0
                x[4 * c + 2] = x3
        floor = 1e-2
        for i in range(n):
            if np.isfinite(hi[i]):
                s_hi[i] = max(hi[i] - x[i], floor)
                z_hi[i] = 1.0 / s_hi[i]
            else:
                s_hi[i] = 1.0
                z_hi[i] = 0.0
            if np.isfinite(lo[i]):
                s_lo[i] = max(x[i] - lo[i], floor)
                z_lo[i] = 1.0 / s_lo[i]
            else:
                s_lo[i] = 1.0
                z_lo[i] = 0.0
        for e in range(ng):
            t = bg[e]
            for i in range(n):
                t -= Ag[e, i] * x[i]
            s_g[e] = max(t, floor)
            z_g[e] = 1.0 / s_g[e]
        for e in range(nu.shape[0]):
            nu[e] = 0.0

    @njit(cache=True, error_model="numpy")
    def objective_one(L, q, pc, w, x):
        """``w.x - sum_j [(q_j - 2) ln s_j + ln(s_j^2 - |u_j|^2)]`` (scaled units)."""
        value = 0.0
        for i in range(x.shape[0]):
            value += w[i] * x[i]
        for j in range(q.shape[0]):
            c = pc[j]
            y0 = 0.0
            uu = 0.0
            for a in range(4):
                t = 0.0
                for b in range(4):
                    t += L[j, a, b] * x[4 * c + b]
                if a == 0:
                    y0 = t
                else:
                    uu += t * t
            value -= (q[j] - 2.0) * math.log(y0) + math.log(y0 * y0 - uu)
        return value

    @njit(cache=True, error_model="numpy")
    def maxdet_one(
        L, q, pc, pad, w, Gr, Fr, lo, hi, Ag, bg,
        x, nu, s_hi, z_hi, s_lo, z_lo, s_g, z_g,
        mode, warm_floor, max_iter, res_tol, mu_tol, fraction, divergence, hist, record,
    ):
        """One MAXDET problem from the start of ``mode`` (``start_one``); the state is updated in
        place. Returns (iterations, code, scaled objective)."""
        start_one(L, q, pc, pad, w, lo, hi, Ag, bg, x, nu, s_hi, z_hi, s_lo, z_lo, s_g, z_g, mode, warm_floor)
        npc = q.shape[0]
        n = x.shape[0]
        k = n // 4
        r = Fr.shape[0]
        ng = bg.shape[0]
        fin_hi = np.zeros(n)
        fin_lo = np.zeros(n)
        hi0 = np.zeros(n)
        lo0 = np.zeros(n)
        n_rows = ng
        for i in range(n):
            if np.isfinite(hi[i]):
                fin_hi[i] = 1.0
                hi0[i] = hi[i]
                n_rows += 1
            if np.isfinite(lo[i]):
                fin_lo[i] = 1.0
                lo0[i] = lo[i]
                n_rows += 1
        scale_p = 1.0
        mx = 0.0
        for i in range(r):
            mx = max(mx, abs(Fr[i]))
        scale_p += mx
        mx = 0.0
        for i in range(n):
            mx = max(mx, abs(hi0[i]), abs(lo0[i]))
        for i in range(ng):
            mx = max(mx, abs(bg[i]))
        scale_b = 1.0 + mx
        w_max = 0.0
        for i in range(n):
            w_max = max(w_max, abs(w[i]))
        y = np.empty((npc, 4))
        dy = np.empty((npc, 4))
        gy = np.empty(4)
        Hy = np.empty((4, 4))
        tmp = np.empty((4, 4))
        grad = np.empty(n)
        Hc = np.empty((k, 4, 4))
        r_d = np.empty(n)
        r_e = np.empty(r)
        r_hi = np.empty(n)
        r_lo = np.empty(n)
        r_g = np.empty(ng)
        d_hi = np.empty(n)
        d_lo = np.empty(n)
        d_g = np.empty(ng)
        dense = ng > 0
        if dense:
            K = np.empty((n, n))
            Kl = np.empty((n, n))
        else:
            K = np.empty((1, 1))
            Kl = np.empty((1, 1))
        Kb = np.empty((k, 4, 4))
        Kbl = np.empty((k, 4, 4))
        KiG = np.empty((n, r))  # M = L^-1 Gr^T
        S = np.empty((r, r))
        Sl = np.empty((r, r))
        col = np.empty(n)
        g = np.empty(n)
        rhs = np.empty(r)
        # directions: affine (a) and combined (c)
        dx = np.empty(n)
        dnu = np.empty(r)
        ds_hi = np.empty(n)
        dz_hi = np.empty(n)
        ds_lo = np.empty(n)
        dz_lo = np.empty(n)
        ds_g = np.empty(ng)
        dz_g = np.empty(ng)
        rc_hi = np.empty(n)
        rc_lo = np.empty(n)
        rc_g = np.empty(ng)
        iterations = 0
        code = MAX_ITER
        for it in range(max_iter + 1):
            # ---- barrier derivatives
            for i in range(n):
                grad[i] = 0.0
            for c in range(k):
                for a in range(4):
                    for b in range(4):
                        Hc[c, a, b] = 0.0
            finite = True
            for j in range(npc):
                c = pc[j]
                for a in range(4):
                    t = 0.0
                    for b in range(4):
                        t += L[j, a, b] * x[4 * c + b]
                    y[j, a] = t
                s = y[j, 0]
                uu = y[j, 1] * y[j, 1] + y[j, 2] * y[j, 2] + y[j, 3] * y[j, 3]
                delta = s * s - uu
                inv_d = 1.0 / delta
                qq = q[j]
                gy[0] = -((qq - 2.0) / s + 2.0 * s * inv_d)
                Hy[0, 0] = (qq - 2.0) / (s * s) - 2.0 * inv_d + 4.0 * s * s * inv_d * inv_d
                for a in range(1, 4):
                    gy[a] = 2.0 * y[j, a] * inv_d
                    h = -4.0 * s * y[j, a] * inv_d * inv_d
                    Hy[0, a] = h
                    Hy[a, 0] = h
                    for b in range(1, 4):
                        Hy[a, b] = 4.0 * inv_d * inv_d * y[j, a] * y[j, b]
                    Hy[a, a] += 2.0 * inv_d
                # x-space: L^T gy, L^T Hy L
                for b in range(4):
                    t = 0.0
                    for a in range(4):
                        t += L[j, a, b] * gy[a]
                    grad[4 * c + b] += t
                for a in range(4):
                    for e in range(4):
                        t = 0.0
                        for d in range(4):
                            t += Hy[a, d] * L[j, d, e]
                        tmp[a, e] = t
                for b in range(4):
                    for e in range(4):
                        t = 0.0
                        for a in range(4):
                            t += L[j, a, b] * tmp[a, e]
                        Hc[c, b, e] += t
            for i in range(n):
                if pad[i]:
                    grad[i] = 0.0
                if not np.isfinite(grad[i]):
                    finite = False
            # ---- residuals
            for i in range(n):
                v = (0.0 if pad[i] else w[i]) + grad[i] + z_hi[i] - z_lo[i]
                for e in range(r):
                    v += Gr[e, i] * nu[e]
                for e in range(ng):
                    v += Ag[e, i] * z_g[e]
                r_d[i] = v
                r_hi[i] = fin_hi[i] * (x[i] + s_hi[i] - hi0[i])
                r_lo[i] = fin_lo[i] * (-x[i] + s_lo[i] + lo0[i])
            for e in range(r):
                v = -Fr[e]
                for i in range(n):
                    v += Gr[e, i] * x[i]
                r_e[e] = v
            for e in range(ng):
                v = s_g[e] - bg[e]
                for i in range(n):
                    v += Ag[e, i] * x[i]
                r_g[e] = v
            comp = 0.0
            for i in range(n):
                comp += fin_hi[i] * s_hi[i] * z_hi[i] + fin_lo[i] * s_lo[i] * z_lo[i]
            for e in range(ng):
                comp += s_g[e] * z_g[e]
            mu = comp / n_rows if n_rows > 0 else 0.0
            res_p = 0.0
            for e in range(r):
                res_p = max(res_p, abs(r_e[e]))
            res_p /= scale_p
            res_b = 0.0
            for i in range(n):
                res_b = max(res_b, abs(r_hi[i]), abs(r_lo[i]))
            for e in range(ng):
                res_b = max(res_b, abs(r_g[e]))
            res_b /= scale_b
            gmax = 0.0
            res_d = 0.0
            xmax = 0.0
            for i in range(n):
                gmax = max(gmax, abs(grad[i]))
                res_d = max(res_d, abs(r_d[i]))
                xmax = max(xmax, abs(x[i]))
                if not np.isfinite(x[i]):
                    finite = False
            res_d /= 1.0 + max(w_max, gmax)
            if not np.isfinite(res_d):
                finite = False
            if res_p <= res_tol and res_b <= res_tol and res_d <= res_tol and mu <= mu_tol:
                code = CONVERGED
                break
            if not finite:
                code = NUMERICAL
                break
            if xmax > divergence:
                code = DIVERGED
                break
            if it == max_iter:
                break
            # ---- Newton matrix and its factors
            for i in range(n):
                d_hi[i] = fin_hi[i] * z_hi[i] / s_hi[i] if fin_hi[i] > 0.0 else 0.0
                d_lo[i] = fin_lo[i] * z_lo[i] / s_lo[i] if fin_lo[i] > 0.0 else 0.0
            for e in range(ng):
                d_g[e] = z_g[e] / s_g[e]
            for c in range(k):
                for a in range(4):
                    for b in range(4):
                        Kb[c, a, b] = Hc[c, a, b]
                    i = 4 * c + a
                    Kb[c, a, a] += d_hi[i] + d_lo[i] + (1.0 if pad[i] else 0.0)
            ok = True
            if dense:
                for i in range(n):
                    for jj in range(n):
                        K[i, jj] = 0.0
                for c in range(k):
                    for a in range(4):
                        for b in range(4):
                            K[4 * c + a, 4 * c + b] = Kb[c, a, b]
                for e in range(ng):
                    de = d_g[e]
                    for i in range(n):
                        ai = Ag[e, i] * de
                        if ai != 0.0:
                            for jj in range(n):
                                K[i, jj] += ai * Ag[e, jj]
                ok = _factor(K, n, Kl)
            else:
                for c in range(k):
                    if not _factor(Kb[c], 4, Kbl[c]):
                        ok = False
            if not ok:
                code = NUMERICAL
                break
            # M = L^-1 Gr^T (K = L L^T) and the Schur complement S = Gr K^-1 Gr^T = M^T M
            for e in range(r):
                for i in range(n):
                    col[i] = Gr[e, i]
                if dense:
                    _forward(Kl, n, col)
                else:
                    for c in range(k):
                        _forward(Kbl[c], 4, col[4 * c : 4 * c + 4])
                for i in range(n):
                    KiG[i, e] = col[i]
            for e in range(r):
                for f in range(e + 1):
                    t = 0.0
                    for i in range(n):
                        t += KiG[i, e] * KiG[i, f]
                    S[e, f] = t
                    S[f, e] = t
            if r > 0 and not _factor(S, r, Sl):
                code = NUMERICAL
                break
            # ---- predictor (affine) then corrector
            n_dir = 2 if n_rows > 0 else 1
            sm = 0.0
            alpha = 0.0
            for stage in range(n_dir):
                if stage == 0 and n_dir == 2:
                    for i in range(n):
                        rc_hi[i] = -fin_hi[i] * s_hi[i] * z_hi[i]
                        rc_lo[i] = -fin_lo[i] * s_lo[i] * z_lo[i]
                    for e in range(ng):
                        rc_g[e] = -s_g[e] * z_g[e]
                elif n_dir == 2:
                    for i in range(n):
                        rc_hi[i] = fin_hi[i] * (sm - s_hi[i] * z_hi[i] - ds_hi[i] * dz_hi[i])
                        rc_lo[i] = fin_lo[i] * (sm - s_lo[i] * z_lo[i] - ds_lo[i] * dz_lo[i])
                    for e in range(ng):
                        rc_g[e] = sm - s_g[e] * z_g[e] - ds_g[e] * dz_g[e]
                else:
                    for i in range(n):
                        rc_hi[i] = 0.0
                        rc_lo[i] = 0.0
                # right-hand side g
                for i in range(n):
                    v = -r_d[i]
                    if fin_hi[i] > 0.0:
                        v -= rc_hi[i] / s_hi[i] + d_hi[i] * r_hi[i]
                    if fin_lo[i] > 0.0:
                        v += rc_lo[i] / s_lo[i] + d_lo[i] * r_lo[i]
                    g[i] = v
                for e in range(ng):
                    t = rc_g[e] / s_g[e] + d_g[e] * r_g[e]
                    for i in range(n):
                        g[i] -= Ag[e, i] * t
                for i in range(n):
                    if pad[i]:
                        g[i] = 0.0
                # h = L^-1 g; dnu = S^-1 (M^T h + r_e); dx = L^-T (h - M dnu)
                if dense:
                    _forward(Kl, n, g)
                else:
                    for c in range(k):
                        _forward(Kbl[c], 4, g[4 * c : 4 * c + 4])
                for e in range(r):
                    t = r_e[e]
                    for i in range(n):
                        t += KiG[i, e] * g[i]
                    rhs[e] = t
                if r > 0:
                    _cho_solve(Sl, r, rhs)
                for e in range(r):
                    dnu[e] = rhs[e]
                for i in range(n):
                    t = g[i]
                    for e in range(r):
                        t -= KiG[i, e] * dnu[e]
                    dx[i] = t
                if dense:
                    _backward(Kl, n, dx)
                else:
                    for c in range(k):
                        _backward(Kbl[c], 4, dx[4 * c : 4 * c + 4])
                for i in range(n):
                    t = dx[i]
                    ds_hi[i] = fin_hi[i] * (-r_hi[i] - t)
                    ds_lo[i] = fin_lo[i] * (-r_lo[i] + t)
                    dz_hi[i] = fin_hi[i] * (rc_hi[i] - z_hi[i] * ds_hi[i]) / s_hi[i] if fin_hi[i] > 0.0 else 0.0
                    dz_lo[i] = fin_lo[i] * (rc_lo[i] - z_lo[i] * ds_lo[i]) / s_lo[i] if fin_lo[i] > 0.0 else 0.0
                for e in range(ng):
                    t = -r_g[e]
                    for i in range(n):
                        t -= Ag[e, i] * dx[i]
                    ds_g[e] = t
                    dz_g[e] = (rc_g[e] - z_g[e] * t) / s_g[e]
                # step length
                for j in range(npc):
                    c = pc[j]
                    for a in range(4):
                        t = 0.0
                        for b in range(4):
                            t += L[j, a, b] * dx[4 * c + b]
                        dy[j, a] = t
                a_max = _cone_alpha(y, dy, q, npc)
                a_max = min(a_max, _ratio(s_hi, ds_hi, fin_hi, n), _ratio(s_lo, ds_lo, fin_lo, n))
                a_max = min(a_max, _ratio(z_hi, dz_hi, fin_hi, n), _ratio(z_lo, dz_lo, fin_lo, n))
                if ng > 0:
                    ones = np.ones(ng)
                    a_max = min(a_max, _ratio(s_g, ds_g, ones, ng), _ratio(z_g, dz_g, ones, ng))
                if stage == 0 and n_dir == 2:
                    a_aff = min(1.0, a_max)
                    comp_aff = 0.0
                    for i in range(n):
                        comp_aff += fin_hi[i] * (s_hi[i] + a_aff * ds_hi[i]) * (z_hi[i] + a_aff * dz_hi[i])
                        comp_aff += fin_lo[i] * (s_lo[i] + a_aff * ds_lo[i]) * (z_lo[i] + a_aff * dz_lo[i])
                    for e in range(ng):
                        comp_aff += (s_g[e] + a_aff * ds_g[e]) * (z_g[e] + a_aff * dz_g[e])
                    mu_aff = comp_aff / n_rows
                    sigma = 0.0
                    if mu > 0.0:
                        ratio = min(max(mu_aff / mu, 0.0), 1.0)
                        sigma = ratio * ratio * ratio
                    sm = max(sigma * mu, 0.1 * mu_tol)
                else:
                    alpha = min(1.0, fraction * a_max)
            if not np.isfinite(alpha):
                alpha = 0.0
            # ---- update
            for i in range(n):
                x[i] += alpha * dx[i]
                s_hi[i] += alpha * ds_hi[i]
                z_hi[i] += alpha * dz_hi[i]
                s_lo[i] += alpha * ds_lo[i]
                z_lo[i] += alpha * dz_lo[i]
            for e in range(r):
                nu[e] += alpha * dnu[e]
            for e in range(ng):
                s_g[e] += alpha * ds_g[e]
                z_g[e] += alpha * dz_g[e]
            iterations += 1
            if record:
                for i in range(n):
                    hist[it, i] = x[i]
        objective = objective_one(L, q, pc, w, x) if code == CONVERGED else np.nan
        return iterations, code, objective

    @njit(cache=True, error_model="numpy", parallel=True)
    def maxdet_batch(
        L, q, pc, pad, w, Gr, Fr, lo, hi, Ag, bg,
        x, nu, s_hi, z_hi, s_lo, z_lo, s_g, z_g,
        modes, warm_floor, max_iter, res_tol, mu_tol, fraction, divergence, iterations, codes, objectives,
    ):
        """``maxdet_one`` on every problem of a batch, in parallel; state updated in place."""
        B = x.shape[0]
        hist = np.empty((1, 1))
        for b in prange(B):
            it, code, obj = maxdet_one(
                L[b], q, pc, pad, w[b], Gr[b], Fr[b], lo[b], hi[b], Ag[b], bg[b],
                x[b], nu[b], s_hi[b], z_hi[b], s_lo[b], z_lo[b], s_g[b], z_g[b],
                modes[b], warm_floor, max_iter, res_tol, mu_tol, fraction, divergence, hist, False,
            )
            iterations[b] = it
            codes[b] = code
            objectives[b] = obj

    @njit(cache=True, error_model="numpy")
    def maxdet_serial(
        L, q, pc, pad, w, Gr, Fr, lo, hi, Ag, bg,
        x, nu, s_hi, z_hi, s_lo, z_lo, s_g, z_g,
        modes, warm_floor, max_iter, res_tol, mu_tol, fraction, divergence, iterations, codes, objectives,
    ):
        """``maxdet_one`` on every problem of a batch, one after the other."""
        B = x.shape[0]
        hist = np.empty((1, 1))
        for b in range(B):
            it, code, obj = maxdet_one(
                L[b], q, pc, pad, w[b], Gr[b], Fr[b], lo[b], hi[b], Ag[b], bg[b],
                x[b], nu[b], s_hi[b], z_hi[b], s_lo[b], z_lo[b], s_g[b], z_g[b],
                modes[b], warm_floor, max_iter, res_tol, mu_tol, fraction, divergence, hist, False,
            )
            iterations[b] = it
            codes[b] = code
            objectives[b] = obj

    def set_threads(n: int) -> None:
        """Threads used by the parallel batch kernel."""
        numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))


if AVAILABLE:

    @njit(cache=True, error_model="numpy")
    def _barrier_value(s0, Sv, u0, Uv, q, r0, Rv, c0, v, c, tau, a_cone):
        """``native._Barrier.value`` for one problem."""
        npc = s0.shape[0]
        p = v.shape[0]
        value = 0.0
        for i in range(p):
            value += (tau * c[i] + c0[i]) * v[i]
        cone = 0.0
        for j in range(npc):
            s = s0[j]
            for i in range(p):
                s += Sv[j, i] * v[i]
            uu = 0.0
            for a in range(3):
                u = u0[j, a]
                for i in range(p):
                    u += Uv[j, a, i] * v[i]
                uu += u * u
            delta = s * s - uu
            if not (s > 0.0 and delta > 0.0):
                return np.inf
            cone -= (q[j] - 2.0) * math.log(s) + math.log(delta)
        lin = 0.0
        for e in range(r0.shape[0]):
            r = r0[e]
            for i in range(p):
                r -= Rv[e, i] * v[i]
            if not r > 0.0:
                return np.inf
            lin -= math.log(r)
        return value + a_cone * cone + lin

    @njit(cache=True, error_model="numpy")
    def _barrier_max_step(s0, Sv, u0, Uv, q, r0, Rv, v, dv):
        """``native._Barrier.max_step`` for one problem."""
        npc = s0.shape[0]
        p = v.shape[0]
        y = np.empty((npc, 4))
        dy = np.empty((npc, 4))
        for j in range(npc):
            s = s0[j]
            ds = 0.0
            for i in range(p):
                s += Sv[j, i] * v[i]
                ds += Sv[j, i] * dv[i]
            y[j, 0] = s
            dy[j, 0] = ds
            for a in range(3):
                u = u0[j, a]
                du = 0.0
                for i in range(p):
                    u += Uv[j, a, i] * v[i]
                    du += Uv[j, a, i] * dv[i]
                y[j, a + 1] = u
                dy[j, a + 1] = du
        best = _cone_alpha(y, dy, q, npc)
        for e in range(r0.shape[0]):
            r = r0[e]
            dr = 0.0
            for i in range(p):
                r -= Rv[e, i] * v[i]
                dr -= Rv[e, i] * dv[i]
            if dr < 0.0:
                best = min(best, -r / dr)
        return best

    @njit(cache=True, error_model="numpy")
    def newton_center_one(s0, Sv, u0, Uv, q, r0, Rv, c0, v, c, tau, a_cone, tol, max_iter, full):
        """``native._newton_center`` for one problem: damped Newton on
        ``tau c.v + c0.v + a_cone B_cone + B_lin`` from strictly feasible ``v`` (updated in place).
        Returns (steps, converged)."""
        npc = s0.shape[0]
        p = v.shape[0]
        nl = r0.shape[0]
        grad = np.empty(p)
        hess = np.empty((p, p))
        Lc = np.empty((p, p))
        dv = np.empty(p)
        trial = np.empty(p)
        Lj = np.empty((4, p))
        HL = np.empty((4, p))
        H = np.empty((4, 4))
        g4 = np.empty(4)
        steps = 0
        converged = False
        for _ in range(max_iter):
            # derivatives
            for i in range(p):
                grad[i] = tau * c[i] + c0[i]
                for k2 in range(p):
                    hess[i, k2] = 0.0
            for j in range(npc):
                s = s0[j]
                for i in range(p):
                    s += Sv[j, i] * v[i]
                    Lj[0, i] = Sv[j, i]
                uu = 0.0
                u = np.empty(3)
                for a in range(3):
                    t = u0[j, a]
                    for i in range(p):
                        t += Uv[j, a, i] * v[i]
                        Lj[a + 1, i] = Uv[j, a, i]
                    u[a] = t
                    uu += t * t
                inv_d = 1.0 / (s * s - uu)
                qq = q[j]
                g4[0] = -((qq - 2.0) / s + 2.0 * s * inv_d)
                H[0, 0] = (qq - 2.0) / (s * s) - 2.0 * inv_d + 4.0 * s * s * inv_d * inv_d
                for a in range(3):
                    g4[a + 1] = 2.0 * u[a] * inv_d
                    h = -4.0 * s * u[a] * inv_d * inv_d
                    H[0, a + 1] = h
                    H[a + 1, 0] = h
                    for b in range(3):
                        H[a + 1, b + 1] = 4.0 * inv_d * inv_d * u[a] * u[b]
                    H[a + 1, a + 1] += 2.0 * inv_d
                for i in range(p):
                    t = 0.0
                    for a in range(4):
                        t += Lj[a, i] * g4[a]
                    grad[i] += a_cone * t
                for a in range(4):
                    for i in range(p):
                        t = 0.0
                        for b in range(4):
                            t += H[a, b] * Lj[b, i]
                        HL[a, i] = t
                for i in range(p):
                    for k2 in range(i + 1):
                        t = 0.0
                        for a in range(4):
                            t += Lj[a, i] * HL[a, k2]
                        hess[i, k2] += a_cone * t
            for e in range(nl):
                r = r0[e]
                for i in range(p):
                    r -= Rv[e, i] * v[i]
                inv_r = 1.0 / r
                for i in range(p):
                    wi = Rv[e, i] * inv_r
                    grad[i] += wi
                    if wi != 0.0:
                        for k2 in range(i + 1):
                            hess[i, k2] += wi * Rv[e, k2] * inv_r
            trace = 0.0
            for i in range(p):
                for k2 in range(i):
                    hess[k2, i] = hess[i, k2]
                trace += hess[i, i]
            reg = 1e-14 * max(trace / p, 1e-300)
            for i in range(p):
                hess[i, i] += reg
            ok = _factor(hess, p, Lc)
            for i in range(p):
                dv[i] = -grad[i]
            if ok:
                _cho_solve(Lc, p, dv)
            lam2 = 0.0
            for i in range(p):
                lam2 -= grad[i] * dv[i]
            f0 = _barrier_value(s0, Sv, u0, Uv, q, r0, Rv, c0, v, c, tau, a_cone)
            if not ok or not np.isfinite(lam2) or lam2 / 2.0 <= max(tol, 1e-14 * abs(f0)):
                converged = ok and np.isfinite(lam2)
                if converged and _barrier_max_step(s0, Sv, u0, Uv, q, r0, Rv, v, dv) > 1.0:
                    for i in range(p):
                        v[i] += dv[i]
                break
            # full: a Newton step backtracked (Armijo); else the damped step 1 / (1 + lambda)
            lam = math.sqrt(max(lam2, 0.0))
            alpha = 1.0 if (full or lam <= 0.25) else 1.0 / (1.0 + lam)
            alpha = min(alpha, 0.99 * _barrier_max_step(s0, Sv, u0, Uv, q, r0, Rv, v, dv))
            accepted = False
            for _ls in range(60):
                for i in range(p):
                    trial[i] = v[i] + alpha * dv[i]
                f1 = _barrier_value(s0, Sv, u0, Uv, q, r0, Rv, c0, trial, c, tau, a_cone)
                if f1 <= f0 - 0.01 * alpha * lam2 + 1e-15 * abs(f0):
                    accepted = True
                    break
                alpha *= 0.5
            steps += 1
            if not accepted:
                converged = lam2 / 2.0 < 1e-6
                break
            for i in range(p):
                v[i] = trial[i]
        return steps, converged

    @njit(cache=True, error_model="numpy")
    def newton_center_serial(
        s0, Sv, u0, Uv, q, r0, Rv, c0, v, c, tau, a_cone, tol, max_iter, full, active, steps, converged
    ):
        """``newton_center_one`` on the active problems of a batch, one after the other."""
        for b in range(v.shape[0]):
            if active[b]:
                st, ok = newton_center_one(
                    s0[b], Sv[b], u0[b], Uv[b], q, r0[b], Rv[b], c0[b], v[b], c[b], tau, a_cone, tol, max_iter, full
                )
                steps[b] = st
                converged[b] = ok

    @njit(cache=True, error_model="numpy", parallel=True)
    def newton_center_batch(
        s0, Sv, u0, Uv, q, r0, Rv, c0, v, c, tau, a_cone, tol, max_iter, full, active, steps, converged
    ):
        """``newton_center_one`` on the active problems of a batch, in parallel."""
        for b in prange(v.shape[0]):
            if active[b]:
                st, ok = newton_center_one(
                    s0[b], Sv[b], u0[b], Uv[b], q, r0[b], Rv[b], c0[b], v[b], c[b], tau, a_cone, tol, max_iter, full
                )
                steps[b] = st
                converged[b] = ok
