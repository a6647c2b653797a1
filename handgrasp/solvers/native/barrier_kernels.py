"""Compiled kernels (numba) of the barrier centering (``barrier.newton_center``), one problem
per loop iteration, problems in parallel, and of a single problem's whole phase-I path
(``margins.maximize_margin``); the same iterations as the NumPy code, with the constants of
``constants.py``. Importing needs numba; ``AVAILABLE`` says whether it loaded.
"""

from __future__ import annotations

import math

import numpy as np

from .constants import (
    ARMIJO,
    ARMIJO_SLACK,
    BARRIER_STEP_FRACTION,
    CENTERING_SLACK,
    DAMPING_THRESHOLD,
    GAP_FALLBACK,
    HESSIAN_REGULARIZATION,
    LINE_SEARCH_STEPS,
    LOOSE_NEWTON_TOL,
    NEWTON_TOL,
    STALL_DECREMENT,
    UNBOUNDED_LIMIT,
    VALUE_PRECISION,
)
from .linalg_kernels import cho_solve, cone_alpha, factor

try:
    from numba import njit, prange

    AVAILABLE = True
except ImportError:  # pragma: no cover - the NumPy path is used instead
    AVAILABLE = False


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
        best = cone_alpha(y, dy, q, npc)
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
        u = np.empty(3)
        steps = 0
        converged = False
        f0 = np.nan
        have_f0 = False  # the value at v is known: the last accepted trial's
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
            reg = HESSIAN_REGULARIZATION * max(trace / p, 1e-300)
            for i in range(p):
                hess[i, i] += reg
            ok = factor(hess, p, Lc)
            for i in range(p):
                dv[i] = -grad[i]
            if ok:
                cho_solve(Lc, p, dv)
            lam2 = 0.0
            for i in range(p):
                lam2 -= grad[i] * dv[i]
            if not have_f0:
                f0 = _barrier_value(s0, Sv, u0, Uv, q, r0, Rv, c0, v, c, tau, a_cone)
            if not ok or not np.isfinite(lam2) or lam2 / 2.0 <= max(tol, VALUE_PRECISION * abs(f0)):
                converged = ok and np.isfinite(lam2)
                if converged and _barrier_max_step(s0, Sv, u0, Uv, q, r0, Rv, v, dv) > 1.0:
                    for i in range(p):
                        v[i] += dv[i]
                break
            # full: a Newton step backtracked (Armijo); else the damped step 1 / (1 + lambda)
            lam = math.sqrt(max(lam2, 0.0))
            alpha = 1.0 if (full or lam <= DAMPING_THRESHOLD) else 1.0 / (1.0 + lam)
            alpha = min(alpha, BARRIER_STEP_FRACTION * _barrier_max_step(s0, Sv, u0, Uv, q, r0, Rv, v, dv))
            accepted = False
            for _ls in range(LINE_SEARCH_STEPS):
                for i in range(p):
                    trial[i] = v[i] + alpha * dv[i]
                f1 = _barrier_value(s0, Sv, u0, Uv, q, r0, Rv, c0, trial, c, tau, a_cone)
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

    @njit(cache=True, error_model="numpy")
    def polish_one(s0, Sv, u0, Uv, q, r0, Rv, c0, v, start, c, tau, tol, max_iter):
        """A margin's polish: full Newton steps (:func:`newton_center_one`) from the primal-dual
        method's point ``v`` (updated in place) into the path's central point at ``tau``. In
        floating point that point can sit on the boundary (a slack computed from ``v`` of 0,
        where the method's own slack is 1e-15): then once more from ``v + (start - v) / tau``,
        ``1 / tau`` of the way back to the method's strictly feasible ``start``, which is inside
        and about as near the optimum as the central point itself. Either way the answer is the
        central point, to the centering tolerance. Returns whether the polish converged."""
        back = v.copy()
        _, ok = newton_center_one(s0, Sv, u0, Uv, q, r0, Rv, c0, v, c, tau, 1.0, tol, max_iter, True)
        if ok:
            return True
        for k in range(v.shape[0]):
            v[k] = back[k] + (start[k] - back[k]) / tau
        _, ok = newton_center_one(s0, Sv, u0, Uv, q, r0, Rv, c0, v, c, tau, 1.0, tol, max_iter, True)
        return ok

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

    @njit(cache=True, error_model="numpy", inline="always")
    def _einsum_dot(a, x, n):
        """``sum_i a[i] x[i]`` rounded as NumPy's ``einsum`` sums a contiguous inner product on
        this build (two lanes, blocks of four pairs taken last to first, then the lanes added),
        so that the compiled path takes the very predictor steps of the NumPy loop."""
        acc0 = 0.0
        acc1 = 0.0
        i = 0
        while n - i >= 8:
            for ch in range(3, -1, -1):
                k = i + 2 * ch
                acc0 = a[k] * x[k] + acc0
                acc1 = a[k + 1] * x[k + 1] + acc1
            i += 8
        while i < n:
            acc0 = a[i] * x[i] + acc0
            if i + 1 < n:
                acc1 = a[i + 1] * x[i + 1] + acc1
            i += 2
        return acc0 + acc1

    @njit(cache=True, error_model="numpy")
    def _max_step_numpy_order(s0, Sv, u0, Uv, q, r0, Rv, v, dv):
        """``Barrier.max_step`` of one problem with the roundings of the NumPy code (``einsum``
        sums, then ``cones.arrow_step``; a NaN propagates like ``np.min``)."""
        npc = s0.shape[0]
        p = v.shape[0]
        best = np.inf
        nan = False
        u = np.empty(3)
        du = np.empty(3)
        for j in range(npc):
            s = s0[j] + _einsum_dot(Sv[j], v, p)
            ds = _einsum_dot(Sv[j], dv, p)
            for a in range(3):
                u[a] = u0[j, a] + _einsum_dot(Uv[j, a], v, p)
                du[a] = _einsum_dot(Uv[j, a], dv, p)
            positive = -s / ds if ds < 0.0 else np.inf
            if q[j] == 1.0:
                alpha = positive
            else:
                a2 = ds * ds - (du[0] * du[0] + du[1] * du[1] + du[2] * du[2])
                b2 = 2.0 * (s * ds - (u[0] * du[0] + u[1] * du[1] + u[2] * du[2]))
                c2 = s * s - (u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
                d2 = b2 * b2 - 4.0 * a2 * c2
                disc = math.sqrt(d2) if d2 > 0.0 else (0.0 if d2 == d2 else np.nan)  # sqrt(np.maximum(d2, 0))
                qroot = -0.5 * (b2 + math.copysign(disc, b2))
                r1 = c2 / qroot if qroot != 0.0 else np.inf
                r2 = qroot / a2 if a2 != 0.0 else np.inf
                if not r1 > 0.0:
                    r1 = np.inf
                if not r2 > 0.0:
                    r2 = np.inf
                alpha = r1 if r1 < r2 else r2
                if not alpha < positive:  # np.minimum: a NaN wins
                    alpha = positive if (positive < alpha or positive != positive) else alpha
            if alpha != alpha:
                nan = True
            elif alpha < best:
                best = alpha
        for e in range(r0.shape[0]):
            r = r0[e] - _einsum_dot(Rv[e], v, p)
            dr = -_einsum_dot(Rv[e], dv, p)
            if dr < 0.0:
                x = -r / dr
                if x != x:
                    nan = True
                elif x < best:
                    best = x
        return np.nan if nan else best

    @njit(cache=True, error_model="numpy")
    def existence_start_one(C, D, A, X0, b, t_cap, p):
        """The barrier offsets of one existence problem at ``x = X0`` and phase I's starting
        point, with the roundings of the NumPy code (``margins._existence_phase1_one``'s einsums,
        then ``margins.initial_margin_point``): ``s0 (1, np)``, ``u0 (1, np, 3)``, ``r0 (1, nl + 1)``
        (the cap row ``t <= t_cap`` last) and ``v (1, p + 1)``."""
        m = X0.shape[0]
        npc = C.shape[0]
        nl = A.shape[0]
        s0 = np.empty((1, npc))
        u0 = np.empty((1, npc, 3))
        r0 = np.empty((1, nl + 1))
        slack = np.inf
        for j in range(npc):
            s0[0, j] = _einsum_dot(C[j], X0, m)
            uu = 0.0
            for a in range(3):
                u = _einsum_dot(D[j, a], X0, m)
                u0[0, j, a] = u
                uu += u * u
            slack = min(slack, s0[0, j] - math.sqrt(uu))
        for k in range(nl):
            r0[0, k] = b[k] - _einsum_dot(A[k], X0, m)
        r0[0, nl] = t_cap
        for k in range(nl + 1):
            slack = min(slack, r0[0, k])
        v = np.zeros((1, p + 1))
        v[0, p] = slack - 1.0
        return s0, u0, r0, v

    @njit(cache=True, error_model="numpy")
    def reaches_cap_one(s0, Sv, u0, Uv, r0, Rv, v):
        """``margins.reaches_cap`` of one problem, with the roundings of the NumPy code."""
        p = v.shape[0]
        nl = r0.shape[0]
        own = np.inf
        for j in range(s0.shape[0]):
            s = s0[j] + _einsum_dot(Sv[j], v, p)
            uu = 0.0
            for a in range(3):
                u = u0[j, a] + _einsum_dot(Uv[j, a], v, p)
                uu += u * u
            own = min(own, s - math.sqrt(uu))
        for e in range(nl - 1):
            own = min(own, r0[e] - _einsum_dot(Rv[e], v, p))
        return own + v[p - 1] >= r0[nl - 1]

    @njit(cache=True, error_model="numpy")
    def maximize_margin_one(
        s0, Sv, u0, Uv, q, r0, Rv, c0, v, nu, stop_when_positive, gap_tol, mu, max_outer, max_iter, capped
    ):
        """``margins.maximize_margin`` for one problem: path following on ``tau`` of
        ``min -tau t + B(v)`` from the strictly feasible ``v`` (updated in place), with the
        centering of ``newton_center_one`` (full steps) and the predictor step of
        ``_max_step_numpy_order``; ``capped``: stop at a centered point that proves ``t* = cap``
        (``reaches_cap_one``).
        Returns (tau, iterations, converged, unbounded)."""
        p = v.shape[0]
        c = np.zeros(p)
        c[p - 1] = -1.0
        tau = 1.0
        iterations = 0
        converged = False
        unbounded = False
        tau_out = 0.0
        have_prev = False
        v_prev = np.empty(p)
        step = np.empty(p)
        v_good = v.copy()  # the last well-centered point and its tau
        tau_good = 0.0
        for _ in range(max_outer):
            last = nu / tau <= gap_tol * CENTERING_SLACK
            tol = NEWTON_TOL if last else LOOSE_NEWTON_TOL
            steps, ok = newton_center_one(s0, Sv, u0, Uv, q, r0, Rv, c0, v, c, tau, 1.0, tol, max_iter, True)
            iterations += steps
            tau_out = tau
            if ok:
                for i in range(p):
                    v_good[i] = v[i]
                tau_good = tau
            # centering can fail at the largest tau (the precision of f); a point centered at a
            # gap below GAP_FALLBACK is then the answer
            stalled = (not ok) and tau_good > 0.0 and nu / max(tau_good, 1e-300) <= GAP_FALLBACK
            if stalled:
                for i in range(p):
                    v[i] = v_good[i]
                tau_out = tau_good
                ok = True
            # np.abs(v).max(initial=0.0) > UNBOUNDED_LIMIT (a NaN makes the max NaN: not big)
            vmax = 0.0
            nan = False
            for i in range(p):
                a = abs(v[i])
                if a != a:
                    nan = True
                elif a > vmax:
                    vmax = a
            big = (not nan) and vmax > UNBOUNDED_LIMIT
            if big:
                unbounded = True
            finished = nu / tau <= gap_tol or big or stalled
            if stop_when_positive and v[p - 1] > 0.0:
                finished = True
            if capped and not finished and reaches_cap_one(s0, Sv, u0, Uv, r0, Rv, v):
                v[p - 1] = r0[r0.shape[0] - 1]  # a point with every slack >= cap: t* = cap, proven
                converged = True
                break
            if finished:
                converged = ok
                break
            if have_prev:
                # predictor: x(mu tau) ~ x + (x - x_prev) / mu
                for i in range(p):
                    step[i] = (v[i] - v_prev[i]) / mu
                alpha = 0.9 * _max_step_numpy_order(s0, Sv, u0, Uv, q, r0, Rv, v, step)
                if not np.isfinite(alpha):
                    alpha = 1.0 if alpha > 0.0 else 0.0  # np.minimum(1, inf) = 1; NaN, -inf: 0
                elif alpha > 1.0:
                    alpha = 1.0
                for i in range(p):
                    v_prev[i] = v[i]
                    v[i] = v[i] + alpha * step[i]
            else:
                for i in range(p):
                    v_prev[i] = v[i]
                have_prev = True
            tau *= mu
        return tau_out, iterations, converged, unbounded

    @njit(cache=True, error_model="numpy")
    def maximize_margin_serial(
        s0, Sv, u0, Uv, q, r0, Rv, c0, v, nu, stop_when_positive, gap_tol, mu, max_outer, max_iter, capped,
        tau, iterations, converged, unbounded,
    ):  # fmt: skip
        """``maximize_margin_one`` on every problem of a batch, one after the other (``v`` and the
        outputs per problem updated in place)."""
        for b in range(v.shape[0]):
            t, it, ok, unb = maximize_margin_one(
                s0[b], Sv[b], u0[b], Uv[b], q, r0[b], Rv[b], c0[b], v[b], nu,
                stop_when_positive, gap_tol, mu, max_outer, max_iter, capped,
            )  # fmt: skip
            tau[b] = t
            iterations[b] = it
            converged[b] = ok
            unbounded[b] = unb

    @njit(cache=True, error_model="numpy", parallel=True)
    def maximize_margin_batch(
        s0, Sv, u0, Uv, q, r0, Rv, c0, v, nu, stop_when_positive, gap_tol, mu, max_outer, max_iter, capped,
        tau, iterations, converged, unbounded,
    ):  # fmt: skip
        """``maximize_margin_serial``, the problems in parallel."""
        for b in prange(v.shape[0]):
            t, it, ok, unb = maximize_margin_one(
                s0[b], Sv[b], u0[b], Uv[b], q, r0[b], Rv[b], c0[b], v[b], nu,
                stop_when_positive, gap_tol, mu, max_outer, max_iter, capped,
            )  # fmt: skip
            tau[b] = t
            iterations[b] = it
            converged[b] = ok
            unbounded[b] = unb
