"""Compiled force-closure margin by blocks per contact, part two (numba): the polish into the
barrier path's central point and the drivers of one grasp and of a stack.

:func:`center_margin` is damped Newton with Armijo backtracking on ``-tau t + B(v)`` (``B``: the
pieces' barrier ``-(q - 2) ln s - ln(s^2 - |u|^2)``), every step in ``E dx = 0``, its systems
those of ``block_kernels`` (``barrier_kernels.newton_center_one``'s method on the forces);
:func:`closure_one` runs the primal-dual method of ``block_kernels.solve_margin`` and then the
polish. Importing needs numba; ``AVAILABLE`` says whether it loaded.
"""

from __future__ import annotations

import math

import numpy as np

from .constants import (
    ARMIJO,
    ARMIJO_SLACK,
    BARRIER_STEP_FRACTION,
    HESSIAN_REGULARIZATION,
    LINE_SEARCH_STEPS,
    STALL_DECREMENT,
    VALUE_PRECISION,
)
from .constants import PD_REFINEMENT_STEPS as REFINEMENT_STEPS
from .constants import PD_REFINEMENT_TOL as REFINEMENT_TOL
from .linalg_kernels import AVAILABLE

if AVAILABLE:
    from numba import njit, prange

    from .block_kernels import (
        DIVERGED,
        STOP_OPTIMUM,
        _factor_blocks,
        _factor_kkt,
        _h_times,
        _kkt_solve,
        _piece,
        inside_margin,
        mirror_blocks,
        solve_margin,
        system_arrays,
        zero_blocks,
    )
    from .linalg_kernels import cho_solve, cone_alpha, factor

    # ------------------------------------------------------------------ the polish
    @njit(cache=True, error_model="numpy")
    def _value(Gl, tc, h, off, dim, xo, xd, q, v, tau, m, yv, n_cone, pull):
        """``-tau t + pull sum_{j < n_cone} s_j + sum_j -(q_j - 2) ln s_j - ln(s_j^2 - |u_j|^2)``
        (inf outside the cones; a half-line's term is ``-ln s``)."""
        value = -tau * v[m]
        for j in range(off.shape[0]):
            _piece(Gl, tc, h, off, dim, xo, xd, j, v, m, yv)
            s = yv[0]
            if j < n_cone:
                value += pull * s
            delta = s * s - (yv[1] * yv[1] + yv[2] * yv[2] + yv[3] * yv[3])
            if not (s > 0.0 and delta > 0.0):
                return np.inf
            value -= (q[j] - 2.0) * math.log(s) + math.log(delta)
        return value

    @njit(cache=True, error_model="numpy")
    def _max_barrier_step(Gl, tc, h, off, dim, xo, xd, q, v, dv, m):
        """The largest step along ``dv`` that keeps every piece in its cone."""
        n = off.shape[0]
        Y = np.empty((n, 4))
        dY = np.empty((n, 4))
        yv = np.empty(4)
        zero_h = np.zeros(h.shape[0])
        for j in range(n):
            _piece(Gl, tc, h, off, dim, xo, xd, j, v, m, yv)
            for a in range(4):
                Y[j, a] = yv[a]
            _piece(Gl, tc, zero_h, off, dim, xo, xd, j, dv, m, yv)
            for a in range(4):
                dY[j, a] = -yv[a]
        return cone_alpha(Y, dY, q, n)

    @njit(cache=True, error_model="numpy")
    def center_margin(Gl, tc, xo, xd, off, dim, pc, starts, sizes, h, q, E, g, v, tau, tol, max_iter, n_cone, pull):
        """Damped Newton on ``-tau t + B(v)`` (``B``: the pieces' barrier
        ``-(q - 2) ln s - ln(s^2 - |u|^2)``; the first ``n_cone`` pieces' ``s`` pulled by ``pull``,
        as the null-space barrier's ``c0``) from strictly feasible ``v`` with ``E x + g t = e``,
        every step in ``E dx + g dt = 0`` (``barrier_kernels.newton_center_one`` with ``full``
        backtracking). Returns (steps, converged)."""
        ne, m = E.shape
        p = m + 1
        n = off.shape[0]
        k = starts.shape[0]
        Hb, Lb, hx, wx, cols, S, Ls, bE, Sb, wk = system_arrays(k, m, ne)
        grad = np.empty(p)
        rhs = np.empty(p)
        r3 = np.empty(ne)
        dv = np.empty(p)
        dy = np.empty(ne)
        cv = np.empty(p)
        cy = np.empty(ne)
        trial = np.empty(p)
        yv = np.empty(4)
        g4 = np.empty(4)
        H4 = np.empty((4, 4))
        J = np.empty((4, 5))
        steps = 0
        converged = False
        f0 = np.nan
        have_f0 = False
        for _ in range(max_iter):
            zero_blocks(Hb, hx)
            for i in range(m):
                grad[i] = 0.0
            grad[m] = -tau
            htt = 0.0
            for j in range(n):
                dj, dc, xs = dim[j], xd[j], xo[j]
                _piece(Gl, tc, h, off, dim, xo, xd, j, v, m, yv)
                s = yv[0]
                uu = yv[1] * yv[1] + yv[2] * yv[2] + yv[3] * yv[3]
                inv_d = 1.0 / (s * s - uu)
                qq = q[j]
                g4[0] = -((qq - 2.0) / s + 2.0 * s * inv_d)
                H4[0, 0] = (qq - 2.0) / (s * s) - 2.0 * inv_d + 4.0 * s * s * inv_d * inv_d
                for a in range(1, 4):
                    g4[a] = 2.0 * yv[a] * inv_d
                    hh = -4.0 * s * yv[a] * inv_d * inv_d
                    H4[0, a] = hh
                    H4[a, 0] = hh
                    for b in range(1, 4):
                        H4[a, b] = 4.0 * inv_d * inv_d * yv[a] * yv[b]
                    H4[a, a] += 2.0 * inv_d
                # d(s, u)/d(x_c, t) = -G's rows of the piece (zero past its rows)
                for a in range(4):
                    for b in range(dc + 1):
                        if a < dj:
                            J[a, b] = -(Gl[j, a, b] if b < dc else tc[j, a])
                        else:
                            J[a, b] = 0.0
                cb = pc[j]
                for b1 in range(dc + 1):
                    gb = pull * J[0, b1] if j < n_cone else 0.0
                    for a in range(4):
                        gb += J[a, b1] * g4[a]
                    if b1 < dc:
                        grad[xs + b1] += gb
                    else:
                        grad[m] += gb
                    for b2 in range(b1 + 1):
                        acc = 0.0
                        for a in range(4):
                            ha = 0.0
                            for b in range(4):
                                ha += H4[a, b] * J[b, b2]
                            acc += J[a, b1] * ha
                        if b1 < dc:
                            Hb[cb, b1, b2] += acc
                        elif b2 < dc:
                            hx[xs + b2] += acc
                        else:
                            htt += acc
            trace = mirror_blocks(Hb, sizes, htt)
            reg = HESSIAN_REGULARIZATION * max(trace / p, 1e-300)
            gscale = 0.0
            for i in range(p):
                gscale = max(gscale, abs(grad[i]))
            gscale = 1.0 + gscale
            ok = _factor_blocks(Hb, starts, sizes, Lb, reg)
            kappa = _factor_kkt(Lb, starts, sizes, hx, htt + reg, E, g, wx, cols, S, Ls, bE, Sb, wk) if ok else 0.0
            ok = kappa > 0.0
            if ok:
                # the step by refinement against H itself: the border's Schur scalar cancels
                # (H is singular along the scaling the normalization excludes)
                for i in range(p):
                    rhs[i] = -grad[i]
                for i in range(ne):
                    r3[i] = 0.0
                for i in range(p):
                    dv[i] = 0.0
                for i in range(ne):
                    dy[i] = 0.0
                for refine in range(1 + REFINEMENT_STEPS):
                    _kkt_solve(Lb, starts, sizes, hx, wx, E, cols, Ls, Sb, kappa, rhs, r3, m, cv, cy)
                    for i in range(p):
                        dv[i] += cv[i]
                    for i in range(ne):
                        dy[i] += cy[i]
                    if refine == REFINEMENT_STEPS:
                        break
                    _h_times(Hb, hx, htt + reg, starts, sizes, dv, m, rhs)
                    worst = 0.0
                    for i in range(p):
                        rhs[i] = -grad[i] - rhs[i]
                    for i in range(ne):
                        acc = -g[i] * dv[m]
                        yi = dy[i]
                        rhs[m] -= g[i] * yi
                        for r in range(m):
                            rhs[r] -= E[i, r] * yi
                            acc -= E[i, r] * dv[r]
                        r3[i] = acc
                        worst = max(worst, abs(acc))
                    for i in range(p):
                        worst = max(worst, abs(rhs[i]))
                    if worst <= REFINEMENT_TOL * gscale:
                        break
            else:
                for i in range(p):
                    dv[i] = 0.0
            lam2 = 0.0
            for i in range(p):
                lam2 -= grad[i] * dv[i]
            if not have_f0:
                f0 = _value(Gl, tc, h, off, dim, xo, xd, q, v, tau, m, yv, n_cone, pull)
            if not ok or not np.isfinite(lam2) or lam2 / 2.0 <= max(tol, VALUE_PRECISION * abs(f0)):
                converged = ok and np.isfinite(lam2)
                if converged and _max_barrier_step(Gl, tc, h, off, dim, xo, xd, q, v, dv, m) > 1.0:
                    for i in range(p):
                        v[i] += dv[i]
                break
            alpha = min(1.0, BARRIER_STEP_FRACTION * _max_barrier_step(Gl, tc, h, off, dim, xo, xd, q, v, dv, m))
            accepted = False
            f1 = f0
            for _ls in range(LINE_SEARCH_STEPS):
                for i in range(p):
                    trial[i] = v[i] + alpha * dv[i]
                f1 = _value(Gl, tc, h, off, dim, xo, xd, q, trial, tau, m, yv, n_cone, pull)
                if f1 <= f0 - ARMIJO * alpha * lam2 + ARMIJO_SLACK * abs(f0):
                    accepted = True
                    break
                alpha *= 0.5
            steps += 1
            if not accepted:
                converged = lam2 / 2.0 < STALL_DECREMENT
                break
            for i in range(p):
                v[i] = trial[i]
            f0 = f1
            have_f0 = True
        return steps, converged

    # ------------------------------------------------------------------ one grasp, a stack
    @njit(cache=True, error_model="numpy")
    def _project(E, g, e, x):
        """``x = (x, t)`` moved onto ``E x + g t = e`` along ``x`` (the least-squares correction;
        ``t = x[m]`` kept); False when ``E E^T`` is singular."""
        ne, m = E.shape
        S = np.empty((ne, ne))
        Ls = np.empty((ne, ne))
        r = np.empty(ne)
        for i in range(ne):
            acc = g[i] * x[m] - e[i]
            for c in range(m):
                acc += E[i, c] * x[c]
            r[i] = acc
            for j in range(i + 1):
                acc = 0.0
                for c in range(m):
                    acc += E[i, c] * E[j, c]
                S[i, j] = acc
                S[j, i] = acc
        if not factor(S, ne, Ls):
            return False
        cho_solve(Ls, ne, r)
        for i in range(ne):
            for c in range(m):
                x[c] -= E[i, c] * r[i]
        return True

    @njit(cache=True, error_model="numpy")
    def closure_one(Gl, tc, xo, xd, off, dim, pc, starts, sizes, q, Vt_r, normal, min_norm, gap_tol, limit, divergence,
                    tau, newton_tol, max_iter):  # fmt: skip
        """The force-closure margin of one grasp: the equalities ``Vt_r x = 0`` (the rows of
        ``Vt`` that span the row space of the balanced ``G``) and ``sum x[normal] = 1``; the
        start ``x0``, the normal-sum vector's part in the null space over its squared length
        (``setup_kernels.closure_basis_one``'s ``x0``), with ``t`` one unit below the smallest
        piece margin; the primal-dual method, the point moved onto the equalities, then the
        polish at ``tau``. Returns ``(code, v, iterations)``: code 0 where all succeeded
        (``v = (x, t)``), 1 where not (also where that null-space part's length is below
        ``min_norm``: the caller's SVD route decides)."""
        r, m = Vt_r.shape
        ne = r + 1
        v = np.zeros(m + 1)
        # x0 = a / |a|^2, a the normal-sum vector without its part in the row space
        a = np.zeros(m)
        for c in normal:
            a[c] = 1.0
        for i in range(r):
            acc = 0.0
            for c in normal:
                acc += Vt_r[i, c]
            for c in range(m):
                a[c] -= acc * Vt_r[i, c]
        norm2 = 0.0
        for c in range(m):
            norm2 += a[c] * a[c]
        if not math.sqrt(norm2) > min_norm:
            return 1, v, 0
        E = np.zeros((ne, m))
        e = np.zeros(ne)
        g = np.zeros(ne)  # the margin is not in the equalities
        for i in range(r):
            for c in range(m):
                E[i, c] = Vt_r[i, c]
        for c in normal:
            E[r, c] = 1.0
        e[r] = 1.0
        for c in range(m):
            v[c] = a[c] / norm2
        mc = 0
        for j in range(dim.shape[0]):
            mc += dim[j]
        h = np.zeros(mc)
        yv = np.empty(4)
        v[m] = inside_margin(Gl, tc, h, off, dim, xo, xd, v, m) - 1.0  # v[m] = 0: the smallest slack
        s = np.empty(mc)
        z = np.empty(mc)
        y = np.empty(ne)
        code, it = solve_margin(
            Gl, tc, xo, xd, off, dim, pc, starts, sizes, h, E, g, e, v, s, z, y, gap_tol, limit, divergence,
            STOP_OPTIMUM,
        )  # fmt: skip
        if code == DIVERGED or not _project(E, g, e, v):  # see block_existence.existence_one
            return 1, v, it
        if not np.isfinite(_value(Gl, tc, h, off, dim, xo, xd, q, v, tau, m, yv, 0, 0.0)):
            return 1, v, it  # the method's point is not strictly inside: the general path
        _, ok = center_margin(
            Gl, tc, xo, xd, off, dim, pc, starts, sizes, h, q, E, g, v, tau, newton_tol, max_iter, off.shape[0], 0.0
        )
        if not ok:
            return 1, v, it
        return 0, v, it

    @njit(cache=True, error_model="numpy")
    def closure_stack(Gl, tc, xo, xd, off, dim, pc, starts, sizes, q, Vt, rank, normal, min_norm, gap_tol, limit,
                      divergence, tau, newton_tol, max_iter):  # fmt: skip
        """:func:`closure_one` of every grasp of a stack (``Vt (B, 6, m)``, ranks ``(B,)``), one
        after the other: ``codes (B,)``, ``v (B, m + 1)``, ``iterations (B,)``."""
        B, _, m = Vt.shape
        codes = np.ones(B, dtype=np.int64)
        out = np.full((B, m + 1), np.nan)
        its = np.zeros(B, dtype=np.int64)
        for b in range(B):
            code, v, it = closure_one(
                Gl, tc, xo, xd, off, dim, pc, starts, sizes, q, Vt[b, : rank[b]], normal, min_norm, gap_tol, limit,
                divergence, tau, newton_tol, max_iter,
            )  # fmt: skip
            codes[b] = code
            out[b] = v
            its[b] = it
        return codes, out, its

    @njit(cache=True, error_model="numpy", parallel=True)
    def closure_stack_parallel(Gl, tc, xo, xd, off, dim, pc, starts, sizes, q, Vt, rank, normal, min_norm, gap_tol,
                               limit, divergence, tau, newton_tol, max_iter):  # fmt: skip
        """:func:`closure_stack`, the grasps in parallel."""
        B, _, m = Vt.shape
        codes = np.ones(B, dtype=np.int64)
        out = np.full((B, m + 1), np.nan)
        its = np.zeros(B, dtype=np.int64)
        for b in prange(B):
            code, v, it = closure_one(
                Gl, tc, xo, xd, off, dim, pc, starts, sizes, q, Vt[b, : rank[b]], normal, min_norm, gap_tol, limit,
                divergence, tau, newton_tol, max_iter,
            )  # fmt: skip
            codes[b] = code
            out[b] = v
            its[b] = it
        return codes, out, its
