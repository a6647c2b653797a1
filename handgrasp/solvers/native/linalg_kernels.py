"""Compiled linear algebra and step lengths shared by the numba kernels (``kernels.py``,
``barrier_kernels.py``): small Cholesky factorizations and the cone step of ``cones.arrow_step``.

Importing needs numba; ``AVAILABLE`` says whether it loaded.
"""

from __future__ import annotations

import math

import numpy as np

from .constants import SHIFT, SHIFT_GROWTH, SHIFT_TRIES
from .kernel_cache import drop_stale_caches
from .numba_blas import load_blas_modules

try:
    from numba import njit

    AVAILABLE = True
    load_blas_modules()  # before the first kernel loads (numba then checks for SciPy's BLAS)
    drop_stale_caches()  # before any kernel below is defined (and loaded from its cache)
except ImportError:  # pragma: no cover - the NumPy path is used instead
    AVAILABLE = False


if AVAILABLE:
    @njit(cache=True, error_model="numpy", inline="always")
    def cholesky(M, n):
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
    def factor(M, n, work):
        """Cholesky of ``M`` into ``work``, with a diagonal shift on failure."""
        for i in range(n):
            for j in range(n):
                work[i, j] = M[i, j]
        if cholesky(work, n):
            return True
        trace = 0.0
        for i in range(n):
            trace += abs(M[i, i])
        shift = SHIFT * max(trace / n, 1e-300)
        for _ in range(SHIFT_TRIES):
            for i in range(n):
                for j in range(n):
                    work[i, j] = M[i, j]
                work[i, i] += shift
            if cholesky(work, n):
                return True
            shift *= SHIFT_GROWTH
        return False

    @njit(cache=True, error_model="numpy", inline="always")
    def cho_solve(Lc, n, v):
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
    def forward(Lc, n, v):
        """``v <- L^-1 v``."""
        for i in range(n):
            t = v[i]
            for p in range(i):
                t -= Lc[i, p] * v[p]
            v[i] = t / Lc[i, i]

    @njit(cache=True, error_model="numpy", inline="always")
    def backward(Lc, n, v):
        """``v <- L^-T v``."""
        for i in range(n - 1, -1, -1):
            t = v[i]
            for p in range(i + 1, n):
                t -= Lc[p, i] * v[p]
            v[i] = t / Lc[i, i]

    @njit(cache=True, error_model="numpy")
    def cone_alpha(y, dy, q, npc):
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
            alpha = soc_step(a, 2.0 * b, c, lin)
            if alpha < best:
                best = alpha
        return best

    @njit(cache=True, error_model="numpy", inline="always")
    def soc_step(a, b, c, lin):
        """The step to a second-order cone's boundary: the smallest positive root of
        ``a alpha^2 + b alpha + c`` (``c = s^2 - |u|^2`` at the point, ``a``, ``b`` of the
        direction; roots taken stably), capped by ``lin``, the step where ``s`` reaches 0."""
        disc = math.sqrt(max(b * b - 4.0 * a * c, 0.0))
        qroot = -0.5 * (b + math.copysign(disc, b))
        r1 = c / qroot if qroot != 0.0 else np.inf
        r2 = qroot / a if a != 0.0 else np.inf
        if not r1 > 0.0:
            r1 = np.inf
        if not r2 > 0.0:
            r2 = np.inf
        return min(r1, r2, lin)

    @njit(cache=True, error_model="numpy")
    def step_ratio(s, ds, fin, n):
        best = np.inf
        for i in range(n):
            if fin[i] > 0.0 and ds[i] < 0.0:
                v = -s[i] / ds[i]
                if v < best:
                    best = v
        return best
