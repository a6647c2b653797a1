"""Compiled kernels (numba) of the native solver's MAXDET primal-dual method (``maxdet.py``),
one problem per loop iteration, problems in parallel. The barrier centering is compiled in
``barrier_kernels.py``, the shared small linear algebra in ``linalg_kernels.py``; every
constant comes from ``constants.py``.

The arithmetic is that of ``maxdet.solve_numpy`` written out with loops (Cholesky instead of
LU for the small symmetric systems), so both give the same iterates up to rounding. Importing
this module needs numba (``pip install handgrasp[fast]``); ``AVAILABLE`` says whether it loaded.
"""

from __future__ import annotations

import math

import numpy as np

from .constants import (
    CENTERING_FLOOR,
    CONVERGED,
    DIVERGED,
    INSIDE_RTOL,
    MAX_ITER,
    NUMERICAL,
    SLACK_FLOOR,
)
from .linalg_kernels import backward, cho_solve, cone_alpha, factor, forward, step_ratio

try:
    import numba
    from numba import njit, prange

    AVAILABLE = True
except ImportError:  # pragma: no cover - the NumPy path is used instead
    AVAILABLE = False


if AVAILABLE:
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
                    if not margin > INSIDE_RTOL * max(size, 1e-300):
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
        floor = SLACK_FLOOR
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
    def checked_objective(C, D, q, w, x, G, F, A, b, length_scale):
        """``solver.checked_maxdet_objective`` compiled: ``w.x - ln det P(x)``, or NaN where ``x``
        is not finite, not strictly inside the cones, not in equilibrium or outside the bounds
        (the same tolerances; the sums may round differently in the last bits)."""
        n = x.shape[0]
        size = 0.0
        for i in range(n):
            if not np.isfinite(x[i]):
                return np.nan
            size = max(size, abs(x[i]))
        value = 0.0
        for i in range(n):
            value += w[i] * x[i]
        barrier = 0.0
        for j in range(C.shape[0]):
            s = 0.0
            for i in range(n):
                s += C[j, i] * x[i]
            uu = 0.0
            for a in range(D.shape[1]):
                t = 0.0
                for i in range(n):
                    t += D[j, a, i] * x[i]
                uu += t * t
            delta = s * s - uu
            if not (s > 0.0 and delta > 0.0 and s - math.sqrt(uu) > 0.0):
                return np.nan
            barrier += (q[j] - 2.0) * math.log(s) + math.log(delta)
        value -= barrier
        if not np.isfinite(value):
            return np.nan
        scale = size
        for i in range(F.shape[0]):
            scale = max(scale, abs(F[i]))
        scale = max(scale, 1e-300)
        residual = 0.0
        for r in range(G.shape[0]):
            t = -F[r]
            for i in range(n):
                t += G[r, i] * x[i]
            residual += t * t
        if not math.sqrt(residual) <= 1e-8 * scale * max(1.0, length_scale):
            return np.nan
        if A.shape[0] > 0:
            bmax = 0.0
            for r in range(b.shape[0]):
                bmax = max(bmax, abs(b[r]))
            tol = 1e-9 * max(scale, bmax)
            for r in range(A.shape[0]):
                t = -b[r]
                for i in range(n):
                    t += A[r, i] * x[i]
                if not t <= tol:
                    return np.nan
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
                ok = factor(K, n, Kl)
            else:
                for c in range(k):
                    if not factor(Kb[c], 4, Kbl[c]):
                        ok = False
            if not ok:
                code = NUMERICAL
                break
            # M = L^-1 Gr^T (K = L L^T) and the Schur complement S = Gr K^-1 Gr^T = M^T M
            for e in range(r):
                for i in range(n):
                    col[i] = Gr[e, i]
                if dense:
                    forward(Kl, n, col)
                else:
                    for c in range(k):
                        forward(Kbl[c], 4, col[4 * c : 4 * c + 4])
                for i in range(n):
                    KiG[i, e] = col[i]
            for e in range(r):
                for f in range(e + 1):
                    t = 0.0
                    for i in range(n):
                        t += KiG[i, e] * KiG[i, f]
                    S[e, f] = t
                    S[f, e] = t
            if r > 0 and not factor(S, r, Sl):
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
                    forward(Kl, n, g)
                else:
                    for c in range(k):
                        forward(Kbl[c], 4, g[4 * c : 4 * c + 4])
                for e in range(r):
                    t = r_e[e]
                    for i in range(n):
                        t += KiG[i, e] * g[i]
                    rhs[e] = t
                if r > 0:
                    cho_solve(Sl, r, rhs)
                for e in range(r):
                    dnu[e] = rhs[e]
                for i in range(n):
                    t = g[i]
                    for e in range(r):
                        t -= KiG[i, e] * dnu[e]
                    dx[i] = t
                if dense:
                    backward(Kl, n, dx)
                else:
                    for c in range(k):
                        backward(Kbl[c], 4, dx[4 * c : 4 * c + 4])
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
                a_max = cone_alpha(y, dy, q, npc)
                a_max = min(a_max, step_ratio(s_hi, ds_hi, fin_hi, n), step_ratio(s_lo, ds_lo, fin_lo, n))
                a_max = min(a_max, step_ratio(z_hi, dz_hi, fin_hi, n), step_ratio(z_lo, dz_lo, fin_lo, n))
                if ng > 0:
                    ones = np.ones(ng)
                    a_max = min(a_max, step_ratio(s_g, ds_g, ones, ng), step_ratio(z_g, dz_g, ones, ng))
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
                    sm = max(sigma * mu, CENTERING_FLOOR * mu_tol)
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

