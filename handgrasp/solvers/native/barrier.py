"""The log barrier of the native solver and its damped Newton centering.

Every problem is written as ``x = x0 + N v`` (``N`` spans the null space of ``G``, plus a
column for a capacity's ``s``; ``v`` may end with a margin variable ``t``). The friction cones
enter through the closed-form log determinants of their arrow blocks (docs/concepts.md):
``ln det [[s I, u], [u^T, s]] = (q - 2) ln s + ln(s^2 - |u|^2)``, the bounds through
``-ln(b - A x)``. :func:`newton_center` minimizes ``tau c.v + a_cone B_cone(v) + B_lin(v)`` by
damped Newton steps, vectorized over a batch of problems of the same shape (or compiled,
``barrier_kernels.py``).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...core.cones import arrow_step
from ...core.grasp import Grasp
from .constants import NEWTON_TOL, run_in_parallel


@dataclass
class Barrier:
    """Affine maps from ``v`` (B, p) to the arrow pieces and the linear slacks.

    s = s0 + Sv v (B, np); u = u0 + Uv v (B, np, 3); r = r0 - Rv v (B, nl); q (np,) block sizes.
    c0 (B, p): a fixed linear term, ``pull * sum_j (s_j - t)`` (the cone pieces' diagonals, >= 0
    on the feasible set), which keeps phase I and the capacity bounded: the cone barrier alone
    decreases without end as the forces grow.
    """

    s0: np.ndarray
    Sv: np.ndarray
    u0: np.ndarray
    Uv: np.ndarray
    q: np.ndarray
    r0: np.ndarray
    Rv: np.ndarray
    c0: np.ndarray
    pull: float = 0.0

    @functools.cached_property
    def degree(self) -> float:
        """Barrier degree ``nu``: size of P plus the number of linear rows (fields are never
        reassigned: a barrier is built whole)."""
        return float(self.q.sum() + self.r0.shape[1])

    def take(self, rows: np.ndarray) -> Barrier:
        """The barrier of the problems ``rows`` of the batch (copies)."""
        return Barrier(
            self.s0[rows], self.Sv[rows], self.u0[rows], self.Uv[rows], self.q,
            self.r0[rows], self.Rv[rows], self.c0[rows], self.pull,
        )

    def pieces(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = self.s0 + np.einsum("bjp,bp->bj", self.Sv, v)
        u = self.u0 + np.einsum("bjap,bp->bja", self.Uv, v)
        r = self.r0 - np.einsum("bkp,bp->bk", self.Rv, v)
        return s, u, r

    def value(self, v: np.ndarray, c: np.ndarray, tau: float, a_cone: float) -> np.ndarray:
        """``tau c.v + c0.v + a_cone B_cone + B_lin``; ``inf`` outside the open domain."""
        s, u, r = self.pieces(v)
        delta = s * s - np.sum(u * u, axis=-1)
        bad = np.any(s <= 0, axis=1) | np.any(delta <= 0, axis=1) | np.any(r <= 0, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cone = -np.sum((self.q - 2) * np.log(s) + np.log(delta), axis=1)
            lin = -np.sum(np.log(r), axis=1)
        out = np.einsum("bp,bp->b", tau * c + self.c0, v) + a_cone * cone + lin
        return np.where(bad, np.inf, out)

    def derivatives(self, v: np.ndarray, c: np.ndarray, tau: float, a_cone: float) -> tuple[np.ndarray, np.ndarray]:
        """Gradient (B, p) and Hessian (B, p, p) of :meth:`value`."""
        s, u, r = self.pieces(v)
        q = self.q
        delta = s * s - np.sum(u * u, axis=-1)
        inv_d = 1.0 / delta
        # gradient of B = -f in (s, u) space
        gs = -((q - 2) / s + 2.0 * s * inv_d)
        gu = 2.0 * u * inv_d[..., None]
        # Hessian of B in (s, u) space, a 4 x 4 block per piece
        H = np.empty(s.shape + (4, 4))
        H[..., 0, 0] = (q - 2) / (s * s) - 2.0 * inv_d + 4.0 * s * s * inv_d**2
        hsu = -4.0 * s[..., None] * u * (inv_d**2)[..., None]
        H[..., 0, 1:] = hsu
        H[..., 1:, 0] = hsu
        H[..., 1:, 1:] = 2.0 * inv_d[..., None, None] * np.eye(3) + 4.0 * (inv_d**2)[..., None, None] * (
            u[..., :, None] * u[..., None, :]
        )
        L = np.concatenate([self.Sv[:, :, None, :], self.Uv], axis=2)  # (B, np, 4, p)
        grad = (
            tau * c + self.c0 + a_cone * (np.einsum("bjp,bj->bp", self.Sv, gs) + np.einsum("bjap,bja->bp", self.Uv, gu))
        )
        HL = np.einsum("bjac,bjcp->bjap", H, L)
        hess = a_cone * np.einsum("bjaq,bjap->bqp", L, HL)
        if r.shape[1]:
            inv_r = 1.0 / r
            grad = grad + np.einsum("bkp,bk->bp", self.Rv, inv_r)
            W = self.Rv * inv_r[..., None]
            hess = hess + np.einsum("bkp,bkq->bpq", W, W)
        return grad, hess

    def max_step(self, v: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """Largest ``alpha`` keeping ``v + alpha dv`` strictly feasible, per problem."""
        s, u, r = self.pieces(v)
        ds = np.einsum("bjp,bp->bj", self.Sv, dv)
        du = np.einsum("bjap,bp->bja", self.Uv, dv)
        alpha = np.min(arrow_step(s, u, ds, du, self.q), axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            if r.shape[1]:
                dr = -np.einsum("bkp,bp->bk", self.Rv, dv)
                alpha = np.minimum(alpha, np.min(np.where(dr < 0, -r / dr, np.inf), axis=1))
        return alpha


def newton_center(
    bar: Barrier,
    v: np.ndarray,
    c: np.ndarray,
    tau: float,
    a_cone: float,
    active: np.ndarray,
    tol: float = NEWTON_TOL,
    max_iter: int = 100,
    history: list[np.ndarray] | None = None,
    kernel: str = "numpy",
    full_steps: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimize ``tau c.v + a_cone B_cone + B_lin`` from strictly feasible ``v``.

    full_steps: Newton steps of length 1 backtracked (fewer steps on the margin paths); else the
    damped ``1 / (1 + lambda)`` of self-concordance, which MAXDET from far away needs.

    kernel ``numba``: the same iteration compiled (``barrier_kernels.newton_center_one``), per problem
    in parallel; used unless a history is recorded.

    Returns the new ``v``, the Newton steps taken per problem and a converged flag.
    Only problems flagged ``active`` move.
    """
    B, p = v.shape
    if history is None and kernel == "numba":
        from . import barrier_kernels as _kernels

        steps = np.zeros(B, dtype=np.int64)
        converged = np.zeros(B, dtype=np.bool_)
        v = np.ascontiguousarray(v, dtype=float)
        run = _kernels.newton_center_batch if run_in_parallel(B) else _kernels.newton_center_serial
        run(
            bar.s0,
            bar.Sv,
            bar.u0,
            bar.Uv,
            bar.q,
            bar.r0,
            bar.Rv,
            bar.c0,
            v,
            np.ascontiguousarray(c, dtype=float),
            float(tau),
            float(a_cone),
            float(tol),
            int(max_iter),
            bool(full_steps),
            np.ascontiguousarray(active),
            steps,
            converged,
        )
        return v, steps, converged
    steps = np.zeros(B, dtype=int)
    done = ~active.copy()
    converged = np.zeros(B, dtype=bool)
    eye = np.eye(p)
    for _ in range(max_iter):
        if np.all(done):
            break
        idx = np.flatnonzero(~done)
        sub = take(bar, idx)
        vi = v[idx]
        grad, hess = sub.derivatives(vi, c[idx], tau, a_cone)
        scale = np.maximum(np.einsum("bii->b", hess) / p, 1e-300)
        hess = hess + (1e-14 * scale)[:, None, None] * eye
        try:
            dv = -np.linalg.solve(hess, grad[..., None])[..., 0]
        except np.linalg.LinAlgError:
            dv = -np.stack([np.linalg.lstsq(h, g, rcond=None)[0] for h, g in zip(hess, grad)])
        lam2 = -np.einsum("bp,bp->b", grad, dv)
        f0 = sub.value(vi, c[idx], tau, a_cone)
        # stop at the tolerance, or where the decrease is below the precision of f
        finished = (lam2 / 2.0 <= np.maximum(tol, 1e-14 * np.abs(f0))) | ~np.isfinite(lam2)
        converged[idx[finished]] = np.isfinite(lam2[finished])
        done[idx[finished]] = True
        # one last full step: in the region of quadratic convergence it squares the error
        last = finished & np.isfinite(lam2)
        if np.any(last):
            fin = idx[last]
            safe = take(bar, fin).max_step(vi[last], dv[last]) > 1.0
            v[fin[safe]] = vi[last][safe] + dv[last][safe]
        move = ~finished
        if not np.any(move):
            break
        idx, vi, dv, lam2, f0 = idx[move], vi[move], dv[move], lam2[move], f0[move]
        sub = take(bar, idx)
        lam = np.sqrt(np.maximum(lam2, 0.0))
        alpha = np.ones_like(lam) if full_steps else np.where(lam > 0.25, 1.0 / (1.0 + lam), 1.0)
        alpha = np.minimum(alpha, 0.99 * sub.max_step(vi, dv))
        for _ls in range(60):
            trial = vi + alpha[:, None] * dv
            f1 = sub.value(trial, c[idx], tau, a_cone)
            ok = f1 <= f0 - 0.01 * alpha * lam2 + 1e-15 * np.abs(f0)
            if np.all(ok):
                break
            alpha = np.where(ok, alpha, 0.5 * alpha)
        v[idx] = np.where(ok[:, None], trial, vi)
        steps[idx] += 1
        stuck = ~ok
        done[idx[stuck]] = True  # no decrease possible: at numerical precision
        converged[idx[stuck]] = lam2[stuck] / 2.0 < 1e-6
        if history is not None:
            history.append(v.copy())
    return v, steps, converged


def take(bar: Barrier, idx: np.ndarray) -> Barrier:
    return Barrier(
        bar.s0[idx], bar.Sv[idx], bar.u0[idx], bar.Uv[idx], bar.q, bar.r0[idx], bar.Rv[idx], bar.c0[idx], bar.pull
    )


def without_margin(bar: Barrier) -> Barrier:
    """The barrier of ``build_barrier(..., margin=False)`` from that of ``margin=True`` (no
    ``t_cap`` row), with the same pull: the margin column dropped, the same numbers to the bit."""
    Sv = np.ascontiguousarray(bar.Sv[..., :-1])
    Uv = np.ascontiguousarray(bar.Uv[..., :-1])
    Rv = np.ascontiguousarray(bar.Rv[..., :-1])
    return Barrier(bar.s0, Sv, bar.u0, Uv, bar.q, bar.r0, Rv, bar.pull * Sv.sum(axis=1), bar.pull)


def build_barrier(
    grasps: Sequence[Grasp],
    X0: np.ndarray,
    N: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    margin: bool,
    t_cap: np.ndarray | None = None,
    pull: float = 0.0,
) -> Barrier:
    """Affine maps for ``x = X0 + N v`` with optional margin ``t`` as the last variable.

    X0 (B, m), N (B, m, p), A (B, nl, m), b (B, nl); t_cap (B,) adds ``t <= t_cap``;
    pull: weight of the fixed term ``pull * sum_j (s_j - t)``.
    """
    C = np.stack([g.cones.C for g in grasps])
    D = np.stack([g.cones.D for g in grasps])
    q = grasps[0].cones.q.astype(float)
    s0 = np.einsum("bjm,bm->bj", C, X0)
    Sv = np.einsum("bjm,bmp->bjp", C, N)
    u0 = np.einsum("bjam,bm->bja", D, X0)
    Uv = np.einsum("bjam,bmp->bjap", D, N)
    r0 = b - np.einsum("bkm,bm->bk", A, X0)
    Rv = np.einsum("bkm,bmp->bkp", A, N)
    if margin:
        Bn = X0.shape[0]
        Sv = np.concatenate([Sv, -np.ones(Sv.shape[:2] + (1,))], axis=2)
        Uv = np.concatenate([Uv, np.zeros(Uv.shape[:3] + (1,))], axis=3)
        Rv = np.concatenate([Rv, np.ones(Rv.shape[:2] + (1,))], axis=2)
        if t_cap is not None:
            p1 = Sv.shape[2]
            row = np.zeros((Bn, 1, p1))
            row[:, 0, -1] = 1.0
            Rv = np.concatenate([Rv, row], axis=1)
            r0 = np.concatenate([r0, t_cap[:, None]], axis=1)
    c0 = pull * Sv.sum(axis=1)
    return Barrier(s0, Sv, u0, Uv, q, r0, Rv, c0, pull)
