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

if AVAILABLE:
    from numba import njit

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
        smallest piece margin ``s0 - |u0|``."""
        m, pz = N.shape
        npc = C.shape[0]
        p = pz + 1
        s0 = np.empty(npc)
        Sv = np.empty((npc, p))
        u0 = np.empty((npc, 3))
        Uv = np.empty((npc, 3, p))
        slack = np.inf
        for j in range(npc):
            t = 0.0
            for i in range(m):
                t += C[j, i] * x0[i]
            s0[j] = t
            for k in range(pz):
                t = 0.0
                for i in range(m):
                    t += C[j, i] * N[i, k]
                Sv[j, k] = t
            Sv[j, pz] = -1.0
            uu = 0.0
            for a in range(3):
                t = 0.0
                for i in range(m):
                    t += D[j, a, i] * x0[i]
                u0[j, a] = t
                uu += t * t
                for k in range(pz):
                    t = 0.0
                    for i in range(m):
                        t += D[j, a, i] * N[i, k]
                    Uv[j, a, k] = t
                Uv[j, a, pz] = 0.0
            slack = min(slack, s0[j] - math.sqrt(uu))
        v = np.zeros(p)
        v[pz] = slack - 1.0
        return s0, Sv, u0, Uv, v
