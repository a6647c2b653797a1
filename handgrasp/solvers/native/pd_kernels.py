"""Compiled primal-dual interior-point method for the margin problems (numba).

A small dense conic program, the form of ECOS and CVXOPT:

    min c.v   s.t.   h - G v = s,   s in K = K_1 x ... x K_n

where each ``K_i`` is a second-order cone ``{(s0, s1): s0 >= |s1|}`` of dimension ``dim_i >= 2``
or the half-line ``s >= 0`` (``dim_i = 1``). Nesterov-Todd scaling, Mehrotra's
predictor-corrector, an infeasible start (slacks pushed inside, duals ``mu0 s^-1``). One
Cholesky factorization of the ``p x p`` matrix ``G^T W^-2 G`` per iteration, two solves.

The two sides of a bound (``a.v <= u`` and ``-a.v <= -l``, half-line rows whose entries negate
each other but for the last column, a margin's) share their work: one product with ``a`` serves
both rows, and both enter ``G^T W^-2 G`` as one outer product ``(1/eta_1^2 + 1/eta_2^2) a a^T``.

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
    def _half_lines(dim, n):
        """``ns``: the cones before the half-lines that end the list (``n`` when the last cone
        is a second-order cone). The cone loops below take those half-lines row by row, in one
        loop without the cones' branches (a hand's bounds are most of its rows: about 5 % of a
        capacity's primal-dual time); the rows are numbered cone by cone, as every caller's."""
        ns = n
        while ns > 0 and dim[ns - 1] == 1:
            ns -= 1
        return ns

    @njit(cache=True, error_model="numpy", inline="always")
    def _first_half(off, n, ns, m):
        """The first row of the half-lines after cone ``ns`` (``m`` when there are none)."""
        return off[ns] if ns < n else m

    @njit(cache=True, error_model="numpy")
    def _inside(x, off, dim, n, ns):
        """Smallest cone margin ``x0 - |x1|`` (``x`` for a half-line) over the cones (``ns``:
        the cones before the half-lines that end the list, :func:`_half_lines`)."""
        worst = np.inf
        for r in range(_first_half(off, n, ns, x.shape[0]), x.shape[0]):
            if x[r] < worst:
                worst = x[r]
        for i in range(ns):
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
    def _max_step(x, dx, off, dim, n, ns):
        """Largest ``alpha`` with ``x + alpha dx`` in the closed cones (``x`` inside)."""
        best = np.inf
        for r in range(_first_half(off, n, ns, x.shape[0]), x.shape[0]):
            lin = -x[r] / dx[r] if dx[r] < 0.0 else np.inf
            if lin < best:
                best = lin
        for i in range(ns):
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
    def _scaling(s, z, off, dim, n, ns, eta, w):
        """Nesterov-Todd scaling of every cone: ``eta`` and the unit hyperbolic vector ``w``
        (``w0^2 - |w1|^2 = 1``) of ``W = eta [[w0, w1^T], [w1, I + w1 w1^T / (1 + w0)]]``;
        a half-line's ``W = eta = sqrt(s / z)``. False when a point left its cone."""
        h = _first_half(off, n, ns, s.shape[0])
        for i in range(ns, n):
            r = h + i - ns
            if not (s[r] > 0.0 and z[r] > 0.0):
                return False
            eta[i] = math.sqrt(s[r] / z[r])
            w[r] = 1.0
        for i in range(ns):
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
    def _apply(x, out, off, dim, n, ns, eta, w, inverse):
        """``out = W x`` (``inverse``: ``W^-1 x``), cone by cone."""
        h = _first_half(off, n, ns, x.shape[0])
        if inverse:
            for i in range(ns, n):
                out[h + i - ns] = x[h + i - ns] / eta[i]
        else:
            for i in range(ns, n):
                out[h + i - ns] = x[h + i - ns] * eta[i]
        for i in range(ns):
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
    def _jordan_solve(lam, a, out, off, dim, n, ns):
        """``out`` with ``lam o out = a`` (the Jordan product of each cone)."""
        for r in range(_first_half(off, n, ns, a.shape[0]), a.shape[0]):
            out[r] = a[r] / lam[r]
        for i in range(ns):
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
    def _jordan_product(x, y, out, off, dim, n, ns):
        for r in range(_first_half(off, n, ns, x.shape[0]), x.shape[0]):
            out[r] = x[r] * y[r]
        for i in range(ns):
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

    @njit(cache=True, error_model="numpy")
    def _shared_rows(G, off, dim, n):
        """Which rows share their products with ``G``. A half-line row whose first ``p - 1``
        entries are the negation of an earlier half-line row's (the two sides ``a.v <= u``,
        ``-a.v <= -l`` of a bound; the last column, a margin's, may differ) is that row's
        twin: ``G[r, :p-1] = sgn[r] G[reps[pos[r]], :p-1]``. Returns ``pos`` (each row's
        representative, a compact index), ``sgn``, ``reps`` (the representatives' rows, ``nu``
        of them) and ``nu``."""
        m, p = G.shape
        q = p - 1
        pos = np.empty(m, dtype=np.int64)
        sgn = np.ones(m)
        reps = np.empty(m, dtype=np.int64)
        half = np.zeros(m, dtype=np.bool_)
        own = np.zeros(m, dtype=np.bool_)  # a half-line representative
        for i in range(n):
            if dim[i] == 1:
                half[off[i]] = True
        nu = 0
        for r in range(m):
            found = -1
            if half[r]:
                for t in range(r - 1, -1, -1):  # nearest first: a bound's sides are near
                    if not own[t]:
                        continue
                    same = True
                    for k in range(q):
                        if G[r, k] != -G[t, k]:
                            same = False
                            break
                    if same:
                        found = t
                        break
            if found >= 0:
                pos[r] = pos[found]
                sgn[r] = -1.0
            else:
                pos[r] = nu
                reps[nu] = r
                nu += 1
                own[r] = half[r]
        return pos, sgn, reps[:nu].copy(), nu

    @njit(cache=True, error_model="numpy", inline="always")
    def _g_times(GrT, gl, pos, sgn, nu, x, y, out):
        """``out = G x`` with each representative's ``G[:, :p-1] x`` once (``GrT``: their rows,
        transposed; ``y`` its work), the twins' by their sign, the last column ``gl``."""
        q = GrT.shape[0]
        for j in range(nu):
            y[j] = 0.0
        for k in range(q):
            xk = x[k]
            for j in range(nu):
                y[j] += GrT[k, j] * xk
        xl = x[q]
        for r in range(out.shape[0]):
            out[r] = sgn[r] * y[pos[r]] + gl[r] * xl

    @njit(cache=True, error_model="numpy", inline="always")
    def _gt_times(GrT, gl, pos, sgn, nu, x, y, out):
        """``out = G^T x``: the twins' entries gathered onto their representative (``y``),
        then the representatives' rows ``GrT`` and the last column ``gl``."""
        q = GrT.shape[0]
        for j in range(nu):
            y[j] = 0.0
        last = 0.0
        for r in range(x.shape[0]):
            y[pos[r]] += sgn[r] * x[r]
            last += gl[r] * x[r]
        for k in range(q):
            out[k] = _dot_row(GrT, k, y, nu)
        out[q] = last

    @njit(cache=True, error_model="numpy")
    def _reaches_cap(gv, h, off, dim, n, t):
        """For a margin program whose last cone is the cap row ``t <= cap`` (``t = v[-1]``,
        ``gv = G v``): does ``v``'s point have every other slack, ``t`` added back, at least the
        cap? Then ``t* = cap`` is proven."""
        own = np.inf
        cap = np.inf
        for i in range(n):
            o, d = off[i], dim[i]
            y0 = h[o] - gv[o]
            if i == n - 1:
                cap = y0 + t
                continue
            nn = 0.0
            for j in range(1, d):
                y = h[o + j] - gv[o + j]
                nn += y * y
            own = min(own, y0 + t - math.sqrt(nn))
        return own >= cap

    @njit(cache=True, error_model="numpy")
    def _positive_inside(gv, h, off, dim, n, ns, t, tmp):
        """For a margin program (``t = v[-1]``, ``gv = G v``): is ``t > 0`` and the slack
        ``h - G v``, computed from ``v`` (not the iterate's ``s``), strictly inside every cone?
        Then ``v`` is a strictly feasible point with a positive margin."""
        if not t > 0.0:
            return False
        for r in range(h.shape[0]):
            tmp[r] = h[r] - gv[r]
        return _inside(tmp, off, dim, n, ns) > 0.0

    @njit(cache=True, error_model="numpy")
    def solve_conic(G, h, c, off, dim, v, s, z, tol, max_iter, divergence, stop):
        """The primal-dual method from ``v`` (updated in place; ``s``, ``z`` receive the final
        slacks and duals) until the gap is below ``tol`` relative to ``max(1, |c.v|)`` and the
        residuals below ``PD_FEASIBILITY_TOL`` relative to the data; a run that stops improving
        for ``PD_STALL`` iterations ends with its best iterate (``_best``). Returns (code,
        iterations). ``stop``: ``STOP_CAP``, the last cone is the cap row of a margin
        ``t = v[-1]``, and a point that reaches the cap (``_reaches_cap``) ends the run too;
        ``STOP_POSITIVE``, the first strictly feasible point with ``t > 0`` ends it (from a strictly
        feasible ``v`` every iterate is feasible: the steps keep ``G v + s = h``).

        The two sides of a bound share their products (:func:`_shared_rows`): ``G x`` and
        ``G^T y`` take one row per pair, and in ``G^T W^-2 G`` a pair's rows give one weighted
        outer product ``(w_1 + w_2) a a^T`` (plus the margin column's terms)."""
        m, p = G.shape
        n = off.shape[0]
        ns = _half_lines(dim, n)
        q = p - 1
        pos, sgn, reps, nu = _shared_rows(G, off, dim, n)
        GrT = np.empty((q, nu))  # the representatives' first p - 1 columns, transposed
        for j in range(nu):
            for k in range(q):
                GrT[k, j] = G[reps[j], k]
        gl = G[:, q].copy()
        Gt = G.T.copy()
        # the half-line representatives (their products enter H weighted) and the cone rows
        hpos = np.full(nu, -1, dtype=np.int64)
        nh = 0
        mc = 0
        for i in range(n):
            if dim[i] == 1:
                j = pos[off[i]]
                if hpos[j] < 0:
                    hpos[j] = nh
                    nh += 1
            else:
                mc += dim[i]
        GhT = np.empty((q, nh))
        for j in range(nu):
            if hpos[j] >= 0:
                for k in range(q):
                    GhT[k, hpos[j]] = GrT[k, j]
        Mc = np.empty((p, mc))  # (W^-1 G)^T on the cones' rows
        Mh = np.empty((q, nh))  # the half-lines' representatives, weighted
        om = np.empty(nh)
        beta = np.empty(nh)
        eta = np.empty(n)
        w = np.empty(m)
        H = np.empty((p, p))
        Lc = np.empty((p, p))
        yc = np.empty(nu)
        gv = np.empty(m)
        gdx = np.empty(m)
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
        _g_times(GrT, gl, pos, sgn, nu, v, yc, gv)
        for r in range(m):
            s[r] = h[r] - gv[r]
        worst = _inside(s, off, dim, n, ns)
        if not worst > 0.0:
            shift = 1.0 - worst
            for r in range(m):
                s[r] += shift * e[r]
        _jordan_solve(s, e, z, off, dim, n, ns)  # z = s^-1
        hn = 0.0
        for r in range(m):
            hn = max(hn, abs(h[r]))
        cn = 0.0
        for k in range(p):
            cn = max(cn, abs(c[k]))
        nu_cones = float(n)
        best = np.inf
        best_it = 0
        best_v, best_s, best_z = v.copy(), s.copy(), z.copy()
        for it in range(max_iter + 1):
            # residuals: rx = G^T z + c, rs = G v + s - h; the gap s.z
            _g_times(GrT, gl, pos, sgn, nu, v, yc, gv)
            _gt_times(GrT, gl, pos, sgn, nu, z, yc, rx)
            for k in range(p):
                rx[k] += c[k]
            for r in range(m):
                rs[r] = gv[r] + s[r] - h[r]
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
            if merit <= 1.0 or (stop == STOP_CAP and _reaches_cap(gv, h, off, dim, n, v[p - 1])):
                return CONVERGED, it
            if stop == STOP_POSITIVE and _positive_inside(gv, h, off, dim, n, ns, v[p - 1], tmp):
                return CONVERGED, it
            if merit < best:
                best = merit
                best_it = it
                best_v[:] = v
                best_s[:] = s
                best_z[:] = z
            if it == max_iter or it - best_it >= PD_STALL:
                return _best(v, s, z, best_v, best_s, best_z, best, tol, MAX_ITER, it)
            mu = gap / nu_cones
            if not _scaling(s, z, off, dim, n, ns, eta, w):
                return _best(v, s, z, best_v, best_s, best_z, best, tol, NUMERICAL, it)
            _apply(z, lam, off, dim, n, ns, eta, w, False)  # lam = W z = W^-1 s
            _normal_matrix(Gt, off, dim, n, eta, w, pos, sgn, gl, GhT, hpos, Mc, Mh, om, beta, H)
            if not factor(H, p, Lc):  # near the optimum: the best iterate may still serve
                return _best(v, s, z, best_v, best_s, best_z, best, tol, NUMERICAL, it)
            _apply(rs, wr, off, dim, n, ns, eta, w, True)  # W^-1 rs
            _jordan_product(lam, lam, lam2, off, dim, n, ns)
            alpha = 0.0
            sigma = 0.0
            for corrector in range(2):
                # rhs of the linearized complementarity, d = lam \ rhs
                if corrector == 0:
                    for r in range(m):
                        rhs[r] = -lam2[r]
                else:
                    _apply(dsa, tmp, off, dim, n, ns, eta, w, True)  # W^-1 ds_a
                    _apply(dza, col, off, dim, n, ns, eta, w, False)  # W dz_a
                    _jordan_product(tmp, col, rhs, off, dim, n, ns)
                    for r in range(m):
                        rhs[r] = -lam2[r] + sigma * mu * e[r] - rhs[r]
                _jordan_solve(lam, rhs, d, off, dim, n, ns)
                # H dx = -rx - G^T W^-1 (W^-1 rs + d) by refinement from dx = 0: near the end the
                # scaling spans many decades and one solve of the normal equations loses the
                # dual residual; each round takes the residual of G^T dz = -rx from G itself. A
                # round whose residual is negligible (REFINEMENT_TOL, far below the stopping
                # tolerance) ends the refinement: its dz is already the final dx's
                for k in range(p):
                    dx[k] = 0.0
                final = False
                for refine in range(1 + REFINEMENT_STEPS):
                    _dual_step(GrT, gl, pos, sgn, nu, wr, d, dx, yc, gdx, col, tmp, dz, off, dim, n, ns, eta, w)
                    # the residual of G^T dz = -rx, from G itself, corrects dx
                    _gt_times(GrT, gl, pos, sgn, nu, dz, yc, corr)
                    worst = 0.0
                    for k in range(p):
                        corr[k] = -rx[k] - corr[k]
                        worst = max(worst, abs(corr[k]))
                    if refine > 0 and worst <= REFINEMENT_TOL * (1.0 + cn):
                        final = True
                        break
                    cho_solve(Lc, p, corr)
                    for k in range(p):
                        dx[k] += corr[k]
                # ds = -G dx - rs; dz for the final dx
                if not final:
                    _dual_step(GrT, gl, pos, sgn, nu, wr, d, dx, yc, gdx, col, tmp, dz, off, dim, n, ns, eta, w)
                for r in range(m):
                    ds[r] = -rs[r] - gdx[r]
                alpha = min(_max_step(s, ds, off, dim, n, ns), _max_step(z, dz, off, dim, n, ns))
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
    def _dual_step(GrT, gl, pos, sgn, nu, wr, d, dx, yc, gdx, col, tmp, dz, off, dim, n, ns, eta, w):
        """``dz = W^-1 (W^-1 G dx + W^-1 rs + d)`` (``gdx`` receives ``G dx``, ``tmp`` ``W dz``)."""
        _g_times(GrT, gl, pos, sgn, nu, dx, yc, gdx)
        _apply(gdx, col, off, dim, n, ns, eta, w, True)
        for r in range(gdx.shape[0]):
            tmp[r] = wr[r] + d[r] + col[r]
        _apply(tmp, dz, off, dim, n, ns, eta, w, True)

    @njit(cache=True, error_model="numpy")
    def _normal_matrix(Gt, off, dim, n, eta, w, pos, sgn, gl, GhT, hpos, Mc, Mh, om, beta, H):
        """``H = G^T W^-2 G``: the cones' rows through ``W^-1`` (``Mc``), each pair of half-line
        rows as one outer product of its representative weighted by both ``1 / eta^2``
        (``Mh``), and the last column's terms of the half-lines (``beta``, their sum of
        squares)."""
        p = H.shape[0]
        q = p - 1
        nh = om.shape[0]
        mc = Mc.shape[1]
        for j in range(nh):
            om[j] = 0.0
            beta[j] = 0.0
        gamma = 0.0
        oc = 0
        for i in range(n):
            o, d = off[i], dim[i]
            if d == 1:
                wt = 1.0 / (eta[i] * eta[i])
                j = hpos[pos[o]]
                om[j] += wt
                beta[j] += sgn[o] * wt * gl[o]
                gamma += wt * gl[o] * gl[o]
                continue
            scale = 1.0 / eta[i]
            w0 = w[o]
            for k in range(p):  # W^-1 of the cone's rows of column k (as _apply)
                dot1 = 0.0
                for kk in range(1, d):
                    dot1 += w[o + kk] * Gt[k, o + kk]
                Mc[k, oc] = scale * (w0 * Gt[k, o] - dot1)
                f = -Gt[k, o] + dot1 / (1.0 + w0)
                for kk in range(1, d):
                    Mc[k, oc + kk] = scale * (Gt[k, o + kk] + f * w[o + kk])
            oc += d
        for j in range(nh):
            r = math.sqrt(om[j])
            for k in range(q):
                Mh[k, j] = r * GhT[k, j]
        for a in range(p):
            for b in range(a + 1):
                t = _dot_row(Mc, a, Mc[b], mc)
                if a < q:
                    t += _dot_row(Mh, a, Mh[b], nh)
                elif b < q:
                    t += _dot_row(GhT, b, beta, nh)
                else:
                    t += gamma
                H[a, b] = t
                H[b, a] = t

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
