"""Compiled per-grasp set-up of the force-closure margin (numba): the closure basis from the
grasp's null space, the barrier's offsets and maps, and phase I's starting point.

A new grasp of a control loop, a sweep or a synthesis needs these once; in NumPy they are two
dozen calls on small arrays (about 100 us on a four-contact grasp), here one call each. The
single question and the batch both take them from here, so a grasp gets the same arrays, to
the bit, alone or in a batch. The formulas are those of ``margins._closure_bases`` and
``barrier.build_barrier`` (NumPy, used without numba). Importing needs numba; ``AVAILABLE``
says whether it loaded.
"""

from __future__ import annotations

import math

import numpy as np

from .linalg_kernels import AVAILABLE

#: The questions of :func:`solve_stack_serial`.
CLOSURE, EXISTENCE, CAPACITY = 0, 1, 2

if AVAILABLE:
    from numba import njit, prange

    from .barrier_kernels import existence_start_one, polish_one, reaches_cap_one
    from .pd_kernels import CONVERGED as PD_CONVERGED
    from .pd_kernels import STOP_CAP, STOP_OPTIMUM, STOP_POSITIVE, solve_conic

    @njit(cache=True, error_model="numpy")
    def closure_basis_one(V, normal_index):
        """``x0 (m,)``, ``N (m, p - 1)`` and ``|a|`` for the null-space basis ``V (m, p)``:
        ``a = V^T E`` (``E``: 1 on the normal components), ``x0 = V a / |a|^2`` and ``N`` the
        columns 2.. of ``V H`` for the Householder reflection ``H`` of ``a``. The caller checks
        ``|a|`` against its tolerance (below it the SVD route decides)."""
        m, p = V.shape
        a = np.zeros(p)
        for i in normal_index:
            for j in range(p):
                a[j] += V[i, j]
        norm2 = 0.0
        for j in range(p):
            norm2 += a[j] * a[j]
        norm_a = math.sqrt(norm2)
        x0 = np.zeros(m)
        N = np.zeros((m, max(p - 1, 0)))
        if p == 0 or not norm_a > 0.0:
            return x0, N, norm_a
        u = a.copy()
        u[0] += math.copysign(norm_a, a[0])
        uu = 0.0
        for j in range(p):
            uu += u[j] * u[j]
        f = 2.0 / uu
        for i in range(m):
            vu = 0.0
            va = 0.0
            for j in range(p):
                vu += V[i, j] * u[j]
                va += V[i, j] * a[j]
            x0[i] = va / norm2
            for j in range(1, p):
                N[i, j - 1] = V[i, j] - f * vu * u[j]
        return x0, N, norm_a

    @njit(cache=True, error_model="numpy")
    def closure_barrier_one(x0, N, C, D):
        """The margin barrier of ``x = x0 + N z`` (``v = (z, t)``): ``s0 (np,)``, ``Sv (np, p)``,
        ``u0 (np, 3)``, ``Uv (np, 3, p)`` with ``p = N.shape[1] + 1`` (the margin column: -1 in
        ``Sv``, 0 in ``Uv``), and phase I's start ``v (p,)``: ``z = 0``, ``t`` one unit below the
        smallest piece margin ``s0 - |u0|`` (:func:`margin_maps_one`, :func:`margin_start_one`
        without bound rows)."""
        m = x0.shape[0]
        Sv, Uv, _ = margin_maps_one(N, C, D, 0.0)
        s0, u0, _, v = margin_start_one(C, D, np.zeros((0, m)), x0, np.zeros(0), N.shape[1])
        return s0, Sv, u0, Uv, v

    @njit(cache=True, error_model="numpy")
    def margin_maps_one(N, C, D, pull):
        """The maps of a margin barrier on ``x = X0 + N z`` (``v = (z, t)``): ``Sv (np, p)``,
        ``Uv (np, 3, p)`` (``p = N.shape[1] + 1``; the margin column -1 in ``Sv``, 0 in ``Uv``)
        and the pull term ``c0 = pull sum_j Sv[j] (p,)``."""
        m, pz = N.shape
        npc = C.shape[0]
        p = pz + 1
        Sv = np.empty((npc, p))
        Uv = np.empty((npc, 3, p))
        c0 = np.zeros(p)
        for j in range(npc):
            for k in range(pz):
                t = 0.0
                for i in range(m):
                    t += C[j, i] * N[i, k]
                Sv[j, k] = t
                for a in range(3):
                    t = 0.0
                    for i in range(m):
                        t += D[j, a, i] * N[i, k]
                    Uv[j, a, k] = t
            Sv[j, pz] = -1.0
            for a in range(3):
                Uv[j, a, pz] = 0.0
            for k in range(p):
                c0[k] += Sv[j, k]
        for k in range(p):
            c0[k] *= pull
        return Sv, Uv, c0

    @njit(cache=True, error_model="numpy")
    def rows_map_one(A, N):
        """``Rv (nl + 1, p)`` of the bound rows ``A (nl, m)`` on ``x = X0 + N z``: ``A N``, the
        margin column of ones, and a last row ``t <= cap`` (0 but 1 in the margin column)."""
        nl, m = A.shape
        pz = N.shape[1]
        p = pz + 1
        Rv = np.zeros((nl + 1, p))
        for r in range(nl):
            for k in range(pz):
                t = 0.0
                for i in range(m):
                    t += A[r, i] * N[i, k]
                Rv[r, k] = t
            Rv[r, pz] = 1.0
        Rv[nl, pz] = 1.0
        return Rv

    @njit(cache=True, error_model="numpy")
    def existence_setup_batch(C, D, N, A, X0, b, t_cap, pull):
        """The phase I barriers of existence problems of one shape (``C (B, np, m)``, ``D``,
        ``N (B, m, p)``, ``A (B, nl, m)``, scaled ``X0 (B, m)``, ``b (B, nl)``, ``t_cap (B,)``):
        ``s0, Sv, u0, Uv, r0, Rv, c0`` and the starts ``v``, each problem by the very functions
        of a single question (:func:`margin_maps_one`, :func:`rows_map_one`,
        ``barrier_kernels.existence_start_one``): the same arrays, to the bit."""
        B, npc, m = C.shape
        pz = N.shape[2]
        p = pz + 1
        nl = A.shape[1]
        s0 = np.empty((B, npc))
        Sv = np.empty((B, npc, p))
        u0 = np.empty((B, npc, 3))
        Uv = np.empty((B, npc, 3, p))
        r0 = np.empty((B, nl + 1))
        Rv = np.empty((B, nl + 1, p))
        c0 = np.empty((B, p))
        v = np.empty((B, p))
        for i in range(B):
            Sv[i], Uv[i], c0[i] = margin_maps_one(N[i], C[i], D[i], pull)
            Rv[i] = rows_map_one(A[i], N[i])
            s, u, r, start = existence_start_one(C[i], D[i], A[i], X0[i], b[i], t_cap[i], pz)
            s0[i], u0[i], r0[i], v[i] = s[0], u[0], r[0], start[0]
        return s0, Sv, u0, Uv, r0, Rv, c0, v

    @njit(cache=True, error_model="numpy")
    def margin_start_one(C, D, A, X0, b, pz):
        """The offsets of a margin barrier at ``x = X0`` without a cap row (the capacity's phase
        I): ``s0 (np,)``, ``u0 (np, 3)``, ``r0 = b - A X0 (nl,)``, and the start ``v (pz + 1,)``:
        ``z = 0``, ``t`` one unit below the smallest slack."""
        m = X0.shape[0]
        npc = C.shape[0]
        nl = A.shape[0]
        s0 = np.empty(npc)
        u0 = np.empty((npc, 3))
        r0 = np.empty(nl)
        slack = np.inf
        for j in range(npc):
            t = 0.0
            for i in range(m):
                t += C[j, i] * X0[i]
            s0[j] = t
            uu = 0.0
            for a in range(3):
                t = 0.0
                for i in range(m):
                    t += D[j, a, i] * X0[i]
                u0[j, a] = t
                uu += t * t
            slack = min(slack, s0[j] - math.sqrt(uu))
        for r in range(nl):
            t = b[r]
            for i in range(m):
                t -= A[r, i] * X0[i]
            r0[r] = t
            slack = min(slack, t)
        v = np.zeros(pz + 1)
        v[pz] = slack - 1.0
        return s0, u0, r0, v

    @njit(cache=True, error_model="numpy")
    def capacity_setup_batch(C, D, N, A, X0, b, pull):
        """The phase I barriers of capacity problems of one shape (``N (B, m, pz)`` with the
        direction as its last column, scaled base forces ``X0``): ``s0, Sv, u0, Uv, r0, Rv, c0``
        and the starts ``v``; one problem alone gets the same arrays (a batch of one)."""
        B, npc, m = C.shape
        pz = N.shape[2]
        p = pz + 1
        nl = A.shape[1]
        s0 = np.empty((B, npc))
        Sv = np.empty((B, npc, p))
        u0 = np.empty((B, npc, 3))
        Uv = np.empty((B, npc, 3, p))
        r0 = np.empty((B, nl))
        Rv = np.empty((B, nl, p))
        c0 = np.empty((B, p))
        v = np.empty((B, p))
        for i in range(B):
            s0[i], Sv[i], u0[i], Uv[i], r0[i], Rv[i], c0[i], v[i] = capacity_setup_one(
                C[i], D[i], N[i], A[i], X0[i], b[i], pull
            )
        return s0, Sv, u0, Uv, r0, Rv, c0, v

    @njit(cache=True, error_model="numpy")
    def capacity_setup_one(C, D, N, A, X0, b, pull):
        """One problem of :func:`capacity_setup_batch` (and of :func:`capacity_one`)."""
        Sv, Uv, c0 = margin_maps_one(N, C, D, pull)
        Rv = rows_map_one(A, N)[: A.shape[0]]
        s0, u0, r0, v = margin_start_one(C, D, A, X0, b, N.shape[1])
        return s0, Sv, u0, Uv, r0, Rv, c0, v

    @njit(cache=True, error_model="numpy")
    def conic_form_one(s0, Sv, u0, Uv, q, r0, Rv, with_g):
        """One barrier as the conic program ``h - G v in K`` of ``margins.conic_form`` (its
        entries copied or negated: the same numbers): ``G (m, p)`` (only with ``with_g``; else
        ``(0, p)``), ``h (m,)``, the cones' offsets and dimensions."""
        npc = s0.shape[0]
        nl = r0.shape[0]
        p = Sv.shape[1]
        n = npc + nl
        dim = np.empty(n, dtype=np.int64)
        off = np.empty(n, dtype=np.int64)
        m = 0
        for j in range(n):
            dim[j] = int(q[j]) if j < npc else 1
            off[j] = m
            m += dim[j]
        h = np.empty(m)
        G = np.empty((m if with_g else 0, p))
        for j in range(npc):
            o = off[j]
            h[o] = s0[j]
            for c in range(dim[j] - 1):
                h[o + 1 + c] = u0[j, c]
            if with_g:
                for k in range(p):
                    G[o, k] = -Sv[j, k]
                    for c in range(dim[j] - 1):
                        G[o + 1 + c, k] = -Uv[j, c, k]
        for r in range(nl):
            o = off[npc + r]
            h[o] = r0[r]
            if with_g:
                for k in range(p):
                    G[o, k] = Rv[r, k]
        return G, h, off, dim

    @njit(cache=True, error_model="numpy")
    def _margin_solve(s0, Sv, u0, Uv, q, r0, Rv, c0, v, gap_tol, limit, divergence, tau, newton_tol, max_iter, capped):
        """``margins.maximize_margin`` on one barrier where the primal-dual method answers, with
        ``v`` (strictly feasible, updated in place): the method to the optimum (``capped``: the
        cap row last, ``STOP_CAP``, then the cap proof ``reaches_cap_one`` sets ``t`` to the cap;
        a negative ``t``, a "no", is answered too: the caller decides), then, unless at the cap,
        the polish into the path's central point at ``tau`` (``barrier_kernels.polish_one``, which steps back from the
        boundary toward the given ``v`` if it must). Returns ``(code, iterations)``: 0 where it
        answered."""
        p = v.shape[0]
        G, h, off, dim = conic_form_one(s0, Sv, u0, Uv, q, r0, Rv, True)
        m = h.shape[0]
        s = np.empty(m)
        z = np.empty(m)
        c = np.zeros(p)
        c[p - 1] = -1.0
        stop = STOP_CAP if capped else STOP_OPTIMUM
        start = v.copy()
        code, it = solve_conic(G, h, c, off, dim, v, s, z, gap_tol, limit, divergence, stop)
        if code != PD_CONVERGED:
            return 1, it
        at_cap = False
        if capped:
            at_cap = reaches_cap_one(s0, Sv, u0, Uv, r0, Rv, v)
            if at_cap:
                v[p - 1] = r0[r0.shape[0] - 1]
        if not at_cap and not polish_one(s0, Sv, u0, Uv, q, r0, Rv, c0, v, start, c, tau, newton_tol, max_iter):
            return 1, it
        return 0, it

    @njit(cache=True, error_model="numpy")
    def capacity_one(C, D, q, N, A, Xb, b, pull, gap_tol, limit, divergence, tau2, newton_tol, max_iter):
        """Both phases of one capacity problem as ``solver._capacity_group`` runs them where the
        primal-dual method answers, in one call: phase I's set-up (the functions of
        :func:`capacity_setup_batch`), its first strictly feasible point with ``t > 0``
        (``STOP_POSITIVE``), phase II without the margin column to its optimum, and the polish
        into the path's central point at ``tau2``. Returns ``(code, v, iterations)``: code 0
        where all of it succeeded (``v``: phase II's ``(z, s)``), else 1 and the caller runs the
        general path, which also classifies the failure."""
        pz = N.shape[1]
        p = pz + 1
        s0, Sv, u0, Uv, r0, Rv, c0, v = capacity_setup_one(C, D, N, A, Xb, b, pull)
        G, h, off, dim = conic_form_one(s0, Sv, u0, Uv, q, r0, Rv, True)
        m = h.shape[0]
        s = np.empty(m)
        z = np.empty(m)
        c = np.zeros(p)
        c[p - 1] = -1.0
        code, it1 = solve_conic(G, h, c, off, dim, v, s, z, gap_tol, limit, divergence, STOP_POSITIVE)
        v2 = v[:pz].copy()
        if code != PD_CONVERGED or not v[p - 1] > 0.0:
            return 1, v2, it1
        # phase II: the barrier without the margin column (barrier.without_margin)
        Sv2 = Sv[:, :pz].copy()
        Uv2 = Uv[:, :, :pz].copy()
        Rv2 = Rv[:, :pz].copy()
        c02 = np.zeros(pz)
        for j in range(Sv2.shape[0]):
            for k in range(pz):
                c02[k] += Sv2[j, k]
        for k in range(pz):
            c02[k] = pull * c02[k]
        code, it2 = _margin_solve(
            s0, Sv2, u0, Uv2, q, r0, Rv2, c02, v2, gap_tol, limit, divergence, tau2, newton_tol, max_iter, False
        )
        return code, v2, it1 + it2

    @njit(cache=True, error_model="numpy")
    def closure_solve_one(s0, Sv, u0, Uv, q, v0, gap_tol, limit, divergence, tau, newton_tol, max_iter):
        """The force-closure margin of one barrier (``closure_barrier_one``'s arrays, start
        ``v0``) as ``margins.maximize_margin`` runs it where the primal-dual method converges
        (:func:`_margin_solve`). Returns ``(code, v, iterations)``: code 0 where it answered,
        else 1 (the caller runs the general path)."""
        p = v0.shape[0]
        v = v0.copy()
        r0, Rv, c0 = np.zeros(0), np.zeros((0, p)), np.zeros(p)  # no bound rows, no pull
        code, it = _margin_solve(
            s0, Sv, u0, Uv, q, r0, Rv, c0, v, gap_tol, limit, divergence, tau, newton_tol, max_iter, False
        )
        return code, v, it

    @njit(cache=True, error_model="numpy")
    def existence_solve_one(s0, Sv, u0, Uv, q, r0, Rv, c0, v0, gap_tol, limit, divergence, tau, newton_tol, max_iter):
        """The existence margin of one barrier (cap row last) as ``margins.maximize_margin``
        runs it where the primal-dual method answers (:func:`_margin_solve`, capped). Returns
        ``(code, v, iterations)``: code 0 for a margin so found, of either sign (a "no" needs
        the caller's certificate), else 1 (the caller runs the general path)."""
        v = v0.copy()
        code, it = _margin_solve(
            s0, Sv, u0, Uv, q, r0, Rv, c0, v, gap_tol, limit, divergence, tau, newton_tol, max_iter, True
        )
        return code, v, it

    @njit(cache=True, error_model="numpy")
    def closure_basis_batch(V, normal_index):
        """:func:`closure_basis_one` of a stack of null-space bases ``V (B, m, p)``: ``x0 (B, m)``,
        ``N (B, m, p - 1)``, ``|a| (B,)``."""
        B, m, p = V.shape
        x0 = np.empty((B, m))
        N = np.empty((B, m, max(p - 1, 0)))
        norm_a = np.empty(B)
        for i in range(B):
            x0[i], N[i], norm_a[i] = closure_basis_one(V[i], normal_index)
        return x0, N, norm_a

    @njit(cache=True, error_model="numpy", inline="always")
    def _solve_at(kind, i, C, D, q, N, A, X0, b, t_cap, pull, gap_tol, limit, divergence, tau, newton_tol, max_iter,
                  codes, v, its):  # fmt: skip
        """Problem ``i`` of :func:`solve_stack_serial`."""
        if kind == CLOSURE:
            s0, Sv, u0, Uv, v0 = closure_barrier_one(X0[i], N[i], C, D)
            code, vi, it = closure_solve_one(
                s0, Sv, u0, Uv, q, v0, gap_tol, limit, divergence, tau, newton_tol, max_iter
            )
        elif kind == EXISTENCE:
            Sv, Uv, c0 = margin_maps_one(N[i], C, D, pull)
            Rv = rows_map_one(A[i], N[i])
            s, u, r, start = existence_start_one(C, D, A[i], X0[i], b[i], t_cap[i], N.shape[2])
            code, vi, it = existence_solve_one(
                s[0], Sv, u[0], Uv, q, r[0], Rv, c0, start[0], gap_tol, limit, divergence, tau, newton_tol, max_iter
            )
        else:
            code, vi, it = capacity_one(
                C, D, q, N[i], A[i], X0[i], b[i], pull, gap_tol, limit, divergence, tau, newton_tol, max_iter
            )
        codes[i] = code
        v[i] = vi
        its[i] = it

    @njit(cache=True, error_model="numpy")
    def solve_stack_serial(kind, C, D, q, N, A, X0, b, t_cap, ok, pull, gap_tol, limit, divergence, tau, newton_tol,
                           max_iter):  # fmt: skip
        """A single question's set-up and solve for every problem of a stack with ``ok``, one after
        the other, in one compiled function for the three questions (one kernel to load per
        process): ``kind`` :data:`CLOSURE` (``closure_barrier_one``, :func:`closure_solve_one`;
        ``X0``, ``N``: the closure bases), :data:`EXISTENCE` (``margins._existence_parts``'s
        kernels, :func:`existence_solve_one`; ``N`` the null spaces ``(B, m, pz)``, rows
        ``A (B, nl, m)``, scaled ``X0``, ``b``, caps ``t_cap``) or :data:`CAPACITY`
        (:func:`capacity_one`; ``N`` with the scaled direction last, ``X0`` the scaled base
        forces; ``tau``: phase II's). Returns ``codes`` (1 where not answered), ``v`` (the
        solution per problem: ``(B, p + 1)``, for the capacity ``(B, p)``), ``iterations``."""
        B = X0.shape[0]
        codes = np.ones(B, dtype=np.int64)
        v = np.full((B, N.shape[2] + (0 if kind == CAPACITY else 1)), np.nan)
        its = np.zeros(B, dtype=np.int64)
        for i in range(B):
            if ok[i]:
                _solve_at(kind, i, C, D, q, N, A, X0, b, t_cap, pull, gap_tol, limit, divergence, tau, newton_tol,
                          max_iter, codes, v, its)  # fmt: skip
        return codes, v, its

    @njit(cache=True, error_model="numpy", parallel=True)
    def solve_stack_parallel(kind, C, D, q, N, A, X0, b, t_cap, ok, pull, gap_tol, limit, divergence, tau, newton_tol,
                             max_iter):  # fmt: skip
        """:func:`solve_stack_serial`, the problems in parallel."""
        B = X0.shape[0]
        codes = np.ones(B, dtype=np.int64)
        v = np.full((B, N.shape[2] + (0 if kind == CAPACITY else 1)), np.nan)
        its = np.zeros(B, dtype=np.int64)
        for i in prange(B):
            if ok[i]:
                _solve_at(kind, i, C, D, q, N, A, X0, b, t_cap, pull, gap_tol, limit, divergence, tau, newton_tol,
                          max_iter, codes, v, its)  # fmt: skip
        return codes, v, its
