"""The native solver: damped Newton barrier methods in the null-space variable.

Every problem is written as ``x = x0 + N v`` (``N`` spans the null space of ``G``, plus a
column for a capacity's ``s``; ``v`` may end with a margin variable ``t``). The friction cones
enter through the closed-form log determinants of their arrow blocks (docs/concepts.md):
``ln det [[s I, u], [u^T, s]] = (q - 2) ln s + ln(s^2 - |u|^2)``, the bounds through
``-ln(b - A x)``. One routine minimizes ``tau c.v + a_cone B_cone(v) + B_lin(v)`` by damped
Newton steps, vectorized over a batch of problems of the same shape:

- phase I (margins): ``max t`` s.t. ``P(x) >= t I``, slacks ``>= t``: path following on
  ``tau``; its central path also yields the dual certificate of a "no";
- phase II (MAXDET): ``min w.x - ln det P(x)`` with the bounds as a vanishing barrier;
- the linear objective over the closed cones (SOCP) and the wrench capacity: path following.

MAXDET itself goes first to the primal-dual method of ``_maxdet.py`` (contact space, no
phase I, warm starts; ``MaxdetSolver`` and ``MaxdetBatchSolver`` keep its arrays for repeated
solves); what it does not settle comes back here. With ``kernel="numba"`` (the default when
numba is installed) both methods run compiled (``_kernels.py``) with the same iterates as the
NumPy code.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...core.cones import arrow_step, stack_cone_pieces
from ...core.exceptions import InvalidInputError
from ...core.grasp import Grasp
from ...core.problems import Bounds, CapacityProblem, ExistenceProblem, ForceClosureProblem, OptimizationProblem
from ...core.results import (
    INFEASIBLE,
    MAX_ITERATIONS,
    NO_INTERIOR,
    NUMERICAL_ERROR,
    OPTIMAL,
    UNBOUNDED,
    CapacityResult,
    Certificate,
    ExistenceResult,
    ForceClosureResult,
    OptimizationResult,
)
from . import maxdet as _maxdet
from .maxdet import scale_of as _scale_of

#: MAXDET methods of NativeSolver.
MAXDET_METHODS = ("primal-dual", "barrier")
#: Relative accuracy of margins and capacities (duality gap / scale).
GAP_TOL = 1e-10
#: Gap (scaled) at which a well-centered point still answers when centering at a larger tau
#: fails for lack of floating-point precision.
GAP_FALLBACK = 1e-8
#: Newton decrement ``lambda^2 / 2`` at which an intermediate centering of a path stops.
LOOSE_NEWTON_TOL = 1e-4
#: Centerings within this factor of the final gap use the tight tolerance.
CENTERING_SLACK = 1e3
#: Newton decrement ``lambda^2 / 2`` at which a centering stops.
NEWTON_TOL = 1e-13
#: Weight of the pull ``sum_j (s_j - t)`` in phase I and the capacity (scaled units). Small:
#: a strong pull bends the central path into a long valley where Newton crawls (seen with
#: existence margins that need large internal forces).
PULL = 1e-3
#: Scaled magnitude past which a problem is declared unbounded.
UNBOUNDED_LIMIT = 1e9


@dataclass
class _Barrier:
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

    @property
    def degree(self) -> float:
        """Barrier degree ``nu``: size of P plus the number of linear rows."""
        return float(self.q.sum() + self.r0.shape[1])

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


def _newton_center(
    bar: _Barrier,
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

    kernel ``numba``: the same iteration compiled (``_kernels.newton_center_one``), per problem
    in parallel; used unless a history is recorded.

    Returns the new ``v``, the Newton steps taken per problem and a converged flag.
    Only problems flagged ``active`` move.
    """
    B, p = v.shape
    if history is None and kernel == "numba":
        from . import kernels as _kernels

        steps = np.zeros(B, dtype=np.int64)
        converged = np.zeros(B, dtype=np.bool_)
        v = np.ascontiguousarray(v, dtype=float)
        run = _kernels.newton_center_batch if B >= _kernels.PARALLEL_MIN else _kernels.newton_center_serial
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
        sub = _take(bar, idx)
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
            safe = _take(bar, fin).max_step(vi[last], dv[last]) > 1.0
            v[fin[safe]] = vi[last][safe] + dv[last][safe]
        move = ~finished
        if not np.any(move):
            break
        idx, vi, dv, lam2, f0 = idx[move], vi[move], dv[move], lam2[move], f0[move]
        sub = _take(bar, idx)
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


def _take(bar: _Barrier, idx: np.ndarray) -> _Barrier:
    return _Barrier(
        bar.s0[idx], bar.Sv[idx], bar.u0[idx], bar.Uv[idx], bar.q, bar.r0[idx], bar.Rv[idx], bar.c0[idx], bar.pull
    )


def _build_barrier(
    grasps: Sequence[Grasp],
    X0: np.ndarray,
    N: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    margin: bool,
    t_cap: np.ndarray | None = None,
    pull: float = 0.0,
) -> _Barrier:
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
    return _Barrier(s0, Sv, u0, Uv, q, r0, Rv, c0, pull)


def _initial_margin_point(bar: _Barrier, p: int) -> np.ndarray:
    """``v = (0, t0)`` with ``t0`` one unit below every slack: strictly feasible."""
    B = bar.s0.shape[0]
    v = np.zeros((B, p + 1))
    zero = np.zeros_like(v)
    s, u, r = bar.pieces(zero)
    slack = np.min(s - np.linalg.norm(u, axis=-1), axis=1)
    if r.shape[1]:
        slack = np.minimum(slack, np.min(r, axis=1))
    v[:, -1] = slack - 1.0
    return v


@dataclass
class _MarginRun:
    v: np.ndarray
    t: np.ndarray
    tau: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    unbounded: np.ndarray


def _maximize_margin(
    bar: _Barrier,
    p: int,
    stop_when_positive: bool = False,
    gap_tol: float = GAP_TOL,
    mu: float = 10.0,
    max_outer: int = 60,
    kernel: str = "numpy",
    max_iter: int = 100,
) -> _MarginRun:
    """Phase I: ``max t`` by path following ``min -tau t + B(v)``; ``tau`` per problem."""
    v = _initial_margin_point(bar, p)
    B = v.shape[0]
    c = np.zeros_like(v)
    c[:, -1] = -1.0
    nu = bar.degree
    tau = 1.0
    iterations = np.zeros(B, dtype=int)
    active = np.ones(B, dtype=bool)
    converged = np.zeros(B, dtype=bool)
    unbounded = np.zeros(B, dtype=bool)
    taus = np.zeros(B)
    v_prev = None
    v_good = v.copy()  # the last well-centered point and its tau
    tau_good = np.zeros(B)
    for _ in range(max_outer):
        # centering between tau steps need not be tight (the path is only followed); the
        # centering that ends the run is (NEWTON_TOL)
        last = nu / tau <= gap_tol * CENTERING_SLACK
        tol = NEWTON_TOL if last else LOOSE_NEWTON_TOL
        v, steps, ok = _newton_center(
            bar, v, c, tau, 1.0, active, tol=tol, max_iter=max_iter, kernel=kernel, full_steps=True
        )
        iterations += steps
        taus[active] = tau
        good = active & ok
        v_good[good] = v[good]
        tau_good[good] = tau
        # centering can fail at the largest tau (the precision of f); a point centered at a
        # gap below GAP_FALLBACK is then the answer
        stalled = active & ~ok & (tau_good > 0) & (nu / np.maximum(tau_good, 1e-300) <= GAP_FALLBACK)
        v[stalled] = v_good[stalled]
        taus[stalled] = tau_good[stalled]
        ok = ok | stalled
        t = v[:, -1]
        big = np.abs(v).max(axis=1, initial=0.0) > UNBOUNDED_LIMIT
        unbounded |= active & big
        finished = active & ((nu / tau <= gap_tol) | big | stalled)
        if stop_when_positive:
            finished |= active & (t > 0)
        converged[finished] = ok[finished]
        active &= ~finished
        if not np.any(active):
            break
        if v_prev is not None:
            # predictor: on the central path x(tau) ~ x* + d / tau, so x(mu tau) ~ x + (x - x_prev) / mu
            step = (v - v_prev) / mu
            alpha = np.minimum(1.0, 0.9 * bar.max_step(v, step))
            alpha = np.where(active & np.isfinite(alpha), alpha, 0.0)
            v_prev = v.copy()
            v = v + alpha[:, None] * step
        else:
            v_prev = v.copy()
        tau *= mu
    return _MarginRun(v, v[:, -1].copy(), taus, iterations, converged, unbounded)


def _dual_certificates(
    bar: _Barrier, v: np.ndarray, tau: np.ndarray, C: np.ndarray, D: np.ndarray, A: np.ndarray, nl: int
) -> tuple[np.ndarray, np.ndarray]:
    """Dual estimates on the central path: cone duals mapped to x-space and bound duals.

    sigma_j = grad f_j / tau (in each second-order cone), nu_k = 1 / (tau r_k).
    Returns ``s_x = sum_j (c_j sigma_js + D_j^T sigma_ju)`` (B, m) and ``nu`` (B, nl).
    """
    s, u, r = bar.pieces(v)
    q = bar.q
    delta = s * s - np.sum(u * u, axis=-1)
    sig_s = ((q - 2) / s + 2.0 * s / delta - bar.pull) / tau[:, None]
    sig_u = (-2.0 * u / delta[..., None]) / tau[:, None, None]
    # the pull shifts the estimate by pull / tau; project back into each (self-dual) cone
    sig_s = np.maximum(sig_s, np.linalg.norm(sig_u, axis=-1))
    s_x = np.einsum("bjm,bj->bm", C, sig_s) + np.einsum("bjam,bja->bm", D, sig_u)
    nu = 1.0 / (tau[:, None] * r[:, :nl])
    return s_x, nu


class NativeSolver:
    """Damped Newton barrier methods on the closed-form arrow-block log determinants.

    gap_tol: relative accuracy of margins and capacities; max_iter: Newton steps per centering;
    kernel: ``auto`` (numba when installed), ``numba`` or ``numpy`` for the MAXDET fast path
    (both give the same answers); maxdet: ``primal-dual`` (the fast path of ``_maxdet.py``,
    falling back to the barrier method where it does not converge) or ``barrier`` (phase I,
    then path following: the original method, kept as the reference and the fallback).
    """

    name = "native"

    def __init__(
        self,
        gap_tol: float = GAP_TOL,
        newton_tol: float = NEWTON_TOL,
        max_iter: int = 100,
        kernel: str = "auto",
        maxdet: str = "primal-dual",
    ):
        self.gap_tol = gap_tol
        self.newton_tol = newton_tol
        self.max_iter = max_iter
        self.kernel = _maxdet.resolve_kernel(kernel)
        if maxdet not in MAXDET_METHODS:
            raise InvalidInputError("maxdet", maxdet, f"choose one of {', '.join(MAXDET_METHODS)}")
        self.maxdet = maxdet

    # ---------------------------------------------------------------- single problems
    def force_closure(self, problem: ForceClosureProblem) -> ForceClosureResult:
        return self.force_closure_batch([problem])[0]

    def existence(self, problem: ExistenceProblem) -> ExistenceResult:
        return self.existence_batch([problem])[0]

    def optimization(self, problem: OptimizationProblem, warm_start: np.ndarray | None = None) -> OptimizationResult:
        """MAXDET (or the linear objective); ``warm_start``: a previous force ``x`` to start from
        (used when strictly inside the cones, e.g. the last answer of a control loop)."""
        warm = None if warm_start is None else [warm_start]
        return self.optimization_batch([problem], record_history=True, warm_start=warm)[0]

    def capacity(self, problem: CapacityProblem) -> CapacityResult:
        return self.capacity_batch([problem])[0]

    def parametrized_maxdet(self, problem: OptimizationProblem, warm_start: bool = True) -> MaxdetSolver:
        """A reusable MAXDET model for ``problem``'s grasp, rows and weights (``MaxdetSolver``)."""
        return MaxdetSolver(problem, kernel=self.kernel, warm_start=warm_start, solver=self)

    # ---------------------------------------------------------------- batches
    def force_closure_batch(self, problems: Sequence[ForceClosureProblem]) -> list[ForceClosureResult]:
        """Force closure of many grasps; grasps of one shape are solved together."""
        return _grouped(problems, self._force_closure_group, lambda p: (p.grasp.models, _closure_dim(p.grasp)))

    def existence_batch(self, problems: Sequence[ExistenceProblem]) -> list[ExistenceResult]:
        return _grouped(
            problems, self._existence_group, lambda p: (p.grasp.models, p.grasp.rank, len(p.inequalities[1]))
        )

    def optimization_batch(
        self,
        problems: Sequence[OptimizationProblem],
        record_history: bool = False,
        warm_start: Sequence[np.ndarray | None] | np.ndarray | None = None,
    ) -> list[OptimizationResult]:
        """Force optimization of many grasps; ``warm_start``: one previous force (or None) per
        problem."""
        if warm_start is None:
            return _grouped(
                problems,
                lambda group: self._optimization_group(group, record_history),
                lambda p: (p.grasp.models, p.grasp.rank, len(p.inequalities[1]), p.objective),
            )
        if len(warm_start) != len(problems):
            raise InvalidInputError("warm_start", len(warm_start), f"needs one entry per problem ({len(problems)})")
        pairs = list(zip(problems, warm_start))
        return _grouped(
            pairs,
            lambda group: self._optimization_group([g[0] for g in group], record_history, [g[1] for g in group]),
            lambda pair: (pair[0].grasp.models, pair[0].grasp.rank, len(pair[0].inequalities[1]), pair[0].objective),
        )

    def capacity_batch(self, problems: Sequence[CapacityProblem]) -> list[CapacityResult]:
        return _grouped(
            problems, self._capacity_group, lambda p: (p.grasp.models, p.grasp.rank, len(p.inequalities[1]))
        )

    # ---------------------------------------------------------------- force closure
    def _force_closure_group(self, problems: Sequence[ForceClosureProblem]) -> list[ForceClosureResult]:
        start = time.perf_counter()
        grasps = [p.grasp for p in problems]
        m = grasps[0].m
        bases = [_closure_basis(g) for g in grasps]
        X0a = np.array([basis[0] for basis in bases])
        Na = np.array([basis[1] for basis in bases])
        feasible_norm = [basis[2] for basis in bases]
        p = Na.shape[2]
        B = len(problems)
        A = np.zeros((B, 0, m))
        b = np.zeros((B, 0))
        bar = _build_barrier(grasps, X0a, Na, A, b, margin=True)
        run = _maximize_margin(bar, p, gap_tol=self.gap_tol, kernel=self.kernel, max_iter=self.max_iter)
        elapsed = (time.perf_counter() - start) / B
        out = []
        for i, (prob, g) in enumerate(zip(problems, grasps)):
            x = X0a[i] + Na[i] @ run.v[i, :p]
            margin = float(run.t[i])
            if not feasible_norm[i]:
                out.append(
                    ForceClosureResult(
                        INFEASIBLE,
                        self.name,
                        int(run.iterations[i]),
                        elapsed,
                        prob,
                        False,
                        g.rank,
                        -np.inf,
                        None,
                        "no internal force has a positive sum of normal components",
                    )
                )
                continue
            status = OPTIMAL if run.converged[i] else MAX_ITERATIONS
            closure = g.rank == 6 and margin > self.gap_tol * 10
            message = "" if g.rank == 6 else f"rank(G) = {g.rank} < 6: some wrenches cannot be resisted"
            out.append(
                ForceClosureResult(
                    status, self.name, int(run.iterations[i]), elapsed, prob, closure, g.rank, margin, x, message
                )
            )
        return out

    # ---------------------------------------------------------------- existence
    def _existence_group(self, problems: Sequence[ExistenceProblem]) -> list[ExistenceResult]:
        start = time.perf_counter()
        B = len(problems)
        results: list[ExistenceResult | None] = [None] * B
        solvable = []
        for i, prob in enumerate(problems):
            if not prob.grasp.in_range(prob.wrench):
                y = prob.grasp.separating_wrench(prob.wrench)
                nl = len(prob.inequalities[1])
                results[i] = ExistenceResult(
                    INFEASIBLE,
                    self.name,
                    0,
                    0.0,
                    prob,
                    False,
                    -np.inf,
                    None,
                    Certificate(y, np.zeros(nl)),
                    "the wrench is not in the range of G",
                )
            else:
                solvable.append(i)
        if solvable:
            sub = [problems[i] for i in solvable]
            run, scales, X0, N, A, b = self._existence_phase1(sub)
            elapsed = (time.perf_counter() - start) / B
            p = N.shape[2]
            for j, i in enumerate(solvable):
                prob = sub[j]
                x = scales[j] * (X0[j] + N[j] @ run.v[j, :p])
                t = float(run.t[j] * scales[j])
                feasible = t >= -self.gap_tol * 10 * scales[j]
                certificate = None
                message = ""
                status = OPTIMAL if run.converged[j] else MAX_ITERATIONS
                if not feasible:
                    certificate = self._certificate(prob, run, j, X0, N, A, b)
                    status = INFEASIBLE
                    if not certificate.verify(prob.grasp, prob.wrench, prob.bounds, tol=1e-7):
                        message = "the dual certificate did not verify"
                results[i] = ExistenceResult(
                    status,
                    self.name,
                    int(run.iterations[j]),
                    elapsed,
                    prob,
                    feasible,
                    min(t, 1.0),
                    x if feasible else None,
                    certificate,
                    message,
                )
        return [r for r in results if r is not None]

    def _existence_phase1(self, problems: Sequence[ExistenceProblem], stop_when_positive: bool = False):
        grasps = [p.grasp for p in problems]
        ineq = [p.inequalities for p in problems]
        X0 = np.array([g.particular_force(p.wrench) for g, p in zip(grasps, problems)])
        scales = np.array([_scale_of(X0[i], ineq[i][1]) for i in range(len(problems))])
        X0 = X0 / scales[:, None]
        N = np.array([g.null_space for g in grasps])
        A = np.array([q[0] for q in ineq]).reshape(len(problems), -1, grasps[0].m)
        b = np.array([q[1] for q in ineq]).reshape(len(problems), -1) / scales[:, None]
        bar = _build_barrier(grasps, X0, N, A, b, margin=True, t_cap=1.0 / scales, pull=PULL)
        run = _maximize_margin(
            bar,
            N.shape[2],
            stop_when_positive=stop_when_positive,
            gap_tol=self.gap_tol,
            kernel=self.kernel,
            max_iter=self.max_iter,
        )
        run.bar = bar  # type: ignore[attr-defined]
        return run, scales, X0, N, A, b

    def _certificate(self, prob: ExistenceProblem, run: _MarginRun, j: int, X0, N, A, b) -> Certificate:
        """A Farkas certificate from the central path of phase I.

        On the central path at parameter ``tau`` the barrier gradients are dual feasible
        (each in its self-dual cone) and ``y.F - nu.b = -t (1 - nu_cap) - nu_total / tau``, which
        is positive once ``tau > nu_total / |t*|``. A moderate ``tau`` centers accurately, so the
        certificate is taken there and checked; a larger ``tau`` is tried if it fails.
        """
        g = prob.grasp
        bar = _take(run.bar, np.array([j]))  # type: ignore[attr-defined]
        nl = A.shape[1]
        c = np.zeros((1, bar.Sv.shape[2]))
        c[0, -1] = -1.0
        t = abs(float(run.t[j])) or 1e-12
        best = None
        for factor in (1e2, 1e3, 1e4, 1e6):
            tau = factor * bar.degree / t
            v, _, _ = _newton_center(
                bar, run.v[j : j + 1].copy(), c, tau, 1.0, np.ones(1, bool), 1e-16, self.max_iter, kernel=self.kernel
            )
            s_x, nu = _dual_certificates(bar, v, np.array([tau]), g.cones.C[None], g.cones.D[None], A[j : j + 1], nl)
            rhs = A[j].T @ nu[0] - s_x[0]
            y = np.linalg.lstsq(g.G.T, rhs, rcond=None)[0]
            norm = np.linalg.norm(np.concatenate([y, nu[0]]))
            best = Certificate(y / norm, nu[0] / norm)
            if best.verify(g, prob.wrench, prob.bounds, tol=1e-9):
                return best
        assert best is not None
        return self._interior_certificate(prob, A[j], b[j]) or best

    def _interior_certificate(self, prob: ExistenceProblem, A: np.ndarray, b: np.ndarray) -> Certificate | None:
        """A certificate strictly inside the dual cones, found as a point of the dual problem.

        Near the boundary of feasibility the central-path estimates are not accurate enough;
        then solve, over ``w = (y, nu)`` with ``y`` in range(G), the bounded dual problem
        ``max y.F - nu.b`` s.t. ``A^T nu - G^T y`` in ``K*`` (its arrow pieces), ``nu >= 0`` and
        ``sum_i s_i3 + sum nu = 1``, by a phase I (an interior point) and path following.
        Every iterate is strictly dual feasible, so one with a positive gap is a valid
        certificate by construction, not an estimate. A and b in scaled units.
        """
        g = prob.grasp
        F = np.asarray(prob.wrench) / _scale_of(g.particular_force(prob.wrench), prob.inequalities[1])
        nl = A.shape[0]
        Ur = g.range_basis
        M = np.hstack([-g.G.T @ Ur, A.T])  # s = M w, w = (alpha, nu), y = Ur alpha
        nw = M.shape[1]
        norm_row = M[g.normal_index].sum(axis=0)
        norm_row[Ur.shape[1] :] += 1.0
        w0 = norm_row / (norm_row @ norm_row)
        _, _, Vt = np.linalg.svd(norm_row[None, :])
        Nw = Vt[1:].T
        dual = stack_cone_pieces(g.contacts, dual=True)
        CM, DM = dual.C @ M, np.einsum("jam,mw->jaw", dual.D, M)
        # nu >= 0 as rows r = nu_k = r0 - Rv v
        sel = np.zeros((nl, nw))
        sel[np.arange(nl), Ur.shape[1] + np.arange(nl)] = 1.0
        q = dual.q.astype(float)

        def barrier(margin: bool) -> _Barrier:
            Sv, Uv, Rv = CM @ Nw, np.einsum("jaw,wp->jap", DM, Nw), -(sel @ Nw)
            if margin:
                Sv = np.concatenate([Sv, -np.ones((Sv.shape[0], 1))], axis=1)
                Uv = np.concatenate([Uv, np.zeros(Uv.shape[:2] + (1,))], axis=2)
                Rv = np.concatenate([Rv, np.ones((nl, 1))], axis=1)
            return _Barrier(
                (CM @ w0)[None],
                Sv[None],
                (DM @ w0)[None],
                Uv[None],
                q,
                (sel @ w0)[None],
                Rv[None],
                np.zeros((1, Sv.shape[1])),
                0.0,
            )

        p = Nw.shape[1]
        run = _maximize_margin(
            barrier(True), p, stop_when_positive=True, gap_tol=self.gap_tol, kernel=self.kernel, max_iter=self.max_iter
        )
        if not run.t[0] > 0:
            return None
        bar = barrier(False)
        v = run.v[:, :p].copy()
        gap_w = np.concatenate([Ur.T @ F, -b])
        c = -(Nw.T @ gap_w)[None]  # minimize -gap
        tau, best = 1.0, None
        for _ in range(40):
            v, _, _ = _newton_center(
                bar, v, c, tau, 1.0, np.ones(1, bool), self.newton_tol, self.max_iter, kernel=self.kernel
            )
            w = w0 + Nw @ v[0]
            y, nu = Ur @ w[: Ur.shape[1]], w[Ur.shape[1] :]
            scale = float(np.linalg.norm(np.concatenate([y, nu])))
            certificate = Certificate(y / scale, np.maximum(nu, 0.0) / scale)
            if gap_w @ w > 0 and certificate.verify(g, prob.wrench, prob.bounds, tol=1e-9):
                best = certificate
                if bar.degree / tau < 1e-3 * (gap_w @ w):  # well inside: stop
                    break
            if bar.degree / tau <= self.gap_tol:
                break
            tau *= 10.0
        return best

    # ---------------------------------------------------------------- optimization
    def _optimization_group(
        self,
        problems: Sequence[OptimizationProblem],
        record_history: bool,
        warm_start: Sequence[np.ndarray | None] | None = None,
    ) -> list[OptimizationResult]:
        if self.maxdet == "barrier" or problems[0].objective != "maxdet":
            return self._optimization_barrier(problems, record_history)
        start = time.perf_counter()
        B = len(problems)
        results: list[OptimizationResult | None] = [None] * B
        todo = [i for i, p in enumerate(problems) if p.grasp.in_range(p.wrench)]
        rest = [i for i in range(B) if i not in set(todo)]
        if todo:
            warm = None if warm_start is None else [warm_start[i] for i in todo]
            fast = _maxdet.solve_problems([problems[i] for i in todo], self.kernel, record_history, warm)
            elapsed = (time.perf_counter() - start) / B
            for i, out in zip(todo, fast):
                if out is None:
                    rest.append(i)
                    continue
                x, iterations, history = out
                prob = problems[i]
                value = objective_value(prob, x)
                if not _acceptable_maxdet(prob, x, value):  # never report a point we cannot vouch for
                    rest.append(i)
                    continue
                results[i] = OptimizationResult(OPTIMAL, self.name, iterations, elapsed, prob, value, x, history)
        if rest:
            rest.sort()
            for i, r in zip(rest, self._optimization_barrier([problems[i] for i in rest], record_history)):
                results[i] = r
        return results  # type: ignore[return-value]

    def _optimization_barrier(
        self, problems: Sequence[OptimizationProblem], record_history: bool
    ) -> list[OptimizationResult]:
        """Phase I, then Newton on ``w.x - ln det P`` (bounds as a vanishing barrier)."""
        start = time.perf_counter()
        B = len(problems)
        existence = [ExistenceProblem(p.grasp, p.bounds, p.wrench) for p in problems]
        results: list[OptimizationResult | None] = [None] * B
        solvable = []
        for i, prob in enumerate(problems):
            if not prob.grasp.in_range(prob.wrench):
                results[i] = OptimizationResult(
                    INFEASIBLE, self.name, 0, 0.0, prob, np.nan, None, None, "the wrench is not in the range of G"
                )
            else:
                solvable.append(i)
        if not solvable:
            return [r for r in results if r is not None]
        sub = [problems[i] for i in solvable]
        run, scales, X0, N, A, b = self._existence_phase1([existence[i] for i in solvable], stop_when_positive=True)
        p = N.shape[2]
        grasps = [q.grasp for q in sub]
        interior = run.t > 0
        bar = _build_barrier(grasps, X0, N, A, b, margin=False)
        v = run.v[:, :p].copy()
        W = np.array([q.weight_vector for q in sub]) * scales[:, None]  # weights in scaled units
        c = np.einsum("bm,bmp->bp", W, N)
        history: list[np.ndarray] | None = [] if record_history else None
        iterations = run.iterations.copy()
        converged = np.zeros(len(sub), dtype=bool)
        unbounded = np.zeros(len(sub), dtype=bool)
        nl = A.shape[1]
        objective_kind = sub[0].objective
        if p == 0:
            converged[:] = True
        elif objective_kind == "maxdet" and nl == 0:
            v, steps, converged = _newton_center(
                bar, v, c, 1.0, 1.0, interior.copy(), self.newton_tol, 5 * self.max_iter, history, self.kernel
            )
            iterations += steps
        else:
            # path following: minimize tau (c.v [+ B_cone for maxdet]) + barrier(rest)
            maxdet = objective_kind == "maxdet"
            nu = float(nl if maxdet else bar.degree)
            tau = 1.0
            active = interior.copy()
            for _ in range(60):
                v, steps, ok = _newton_center(
                    bar, v, c, tau, tau if maxdet else 1.0, active, self.newton_tol, self.max_iter, history, self.kernel
                )
                iterations += steps
                big = np.abs(v).max(axis=1, initial=0.0) > UNBOUNDED_LIMIT
                unbounded |= active & big
                finished = active & ((nu / tau <= self.gap_tol) | big)
                converged[finished] = ok[finished]
                active &= ~finished
                if not np.any(active):
                    break
                tau *= 10.0
        big = np.abs(v).max(axis=1, initial=0.0) > UNBOUNDED_LIMIT
        unbounded |= big
        elapsed = (time.perf_counter() - start) / B
        for j, i in enumerate(solvable):
            prob = sub[j]
            if not interior[j]:
                t = run.t[j] * scales[j]
                status = INFEASIBLE if t < -self.gap_tol * 10 * scales[j] else NO_INTERIOR
                msg = (
                    "no contact force satisfies the cones and bounds"
                    if status == INFEASIBLE
                    else ("the feasible set has no strictly feasible force: ln det P is undefined")
                )
                results[i] = OptimizationResult(
                    status, self.name, int(iterations[j]), elapsed, prob, np.nan, None, None, msg
                )
                continue
            x = scales[j] * (X0[j] + N[j] @ v[j])
            if unbounded[j]:
                status = UNBOUNDED
            elif not np.all(np.isfinite(x)):
                status = NUMERICAL_ERROR
            else:
                status = OPTIMAL if converged[j] else MAX_ITERATIONS
            hist = None
            if history:
                hist = np.array([scales[j] * (X0[j] + N[j] @ h[j]) for h in history])[:, prob.grasp.normal_index]
            results[i] = OptimizationResult(
                status, self.name, int(iterations[j]), elapsed, prob, objective_value(prob, x), x, hist
            )
        return [r for r in results if r is not None]

    # ---------------------------------------------------------------- capacity
    def _capacity_group(self, problems: Sequence[CapacityProblem]) -> list[CapacityResult]:
        start = time.perf_counter()
        out: list[CapacityResult] = []
        B = len(problems)
        inside = [p for p in problems if p.grasp.in_range(p.direction)]
        results: dict[int, CapacityResult] = {}
        for i, prob in enumerate(problems):
            if not prob.grasp.in_range(prob.direction):
                results[i] = self._capacity_off_range(prob)
        idx = [i for i in range(B) if i not in results]
        if idx:
            sub = [problems[i] for i in idx]
            grasps = [p.grasp for p in sub]
            ineq = [p.inequalities for p in sub]
            Xb = np.array([g.particular_force(p.base_wrench) for g, p in zip(grasps, sub)])
            Xd = np.array([g.particular_force(p.direction) for g, p in zip(grasps, sub)])
            scales = np.array([_scale_of(Xb[i], Xd[i], ineq[i][1]) for i in range(len(sub))])
            Xb = Xb / scales[:, None]
            Xd = Xd / scales[:, None]
            N = np.concatenate([np.array([g.null_space for g in grasps]), Xd[:, :, None]], axis=2)
            m = grasps[0].m
            A = np.array([q[0] for q in ineq]).reshape(len(sub), -1, m)
            b = np.array([q[1] for q in ineq]).reshape(len(sub), -1) / scales[:, None]
            p = N.shape[2]
            bar1 = _build_barrier(grasps, Xb, N, A, b, margin=True, pull=PULL)
            run = _maximize_margin(
                bar1, p, stop_when_positive=True, gap_tol=self.gap_tol, kernel=self.kernel, max_iter=self.max_iter
            )
            interior = run.t > 0
            bar = _build_barrier(grasps, Xb, N, A, b, margin=False, pull=PULL)
            v = run.v[:, :p].copy()
            c = np.zeros_like(v)
            c[:, -1] = -1.0
            iterations = run.iterations.copy()
            converged = np.zeros(len(sub), dtype=bool)
            unbounded = np.zeros(len(sub), dtype=bool)
            tau = 1.0
            active = interior.copy()
            nu = bar.degree
            for _ in range(60):
                v, steps, ok = _newton_center(
                    bar, v, c, tau, 1.0, active, self.newton_tol, self.max_iter, kernel=self.kernel
                )
                iterations += steps
                big = np.abs(v).max(axis=1, initial=0.0) > UNBOUNDED_LIMIT
                unbounded |= active & big
                finished = active & ((nu / tau <= self.gap_tol * max(1.0, 0.0)) | big)
                converged[finished] = ok[finished]
                active &= ~finished
                if not np.any(active):
                    break
                tau *= 10.0
            elapsed = (time.perf_counter() - start) / B
            for j, i in enumerate(idx):
                prob = sub[j]
                if not interior[j]:
                    if run.t[j] < -self.gap_tol * 10:
                        results[i] = CapacityResult(
                            INFEASIBLE,
                            self.name,
                            int(iterations[j]),
                            elapsed,
                            prob,
                            -np.inf,
                            None,
                            "no force satisfies the cones and bounds for any s",
                        )
                    else:
                        results[i] = _capacity_without_interior(prob, int(iterations[j]), elapsed)
                    continue
                if unbounded[j]:
                    results[i] = CapacityResult(UNBOUNDED, self.name, int(iterations[j]), elapsed, prob, np.inf, None)
                    continue
                s_value = float(v[j, -1])
                x = scales[j] * (Xb[j] + N[j] @ v[j])
                status = OPTIMAL if converged[j] else MAX_ITERATIONS
                results[i] = CapacityResult(status, self.name, int(iterations[j]), elapsed, prob, s_value, x)
        del inside, out
        return [results[i] for i in range(B)]

    def _capacity_off_range(self, prob: CapacityProblem) -> CapacityResult:
        """``d`` not in range(G): only the ``s`` that cancels ``F0``'s off-range part can work."""
        g = prob.grasp
        d_perp = g.wrench_residual(prob.direction)
        f_perp = g.wrench_residual(prob.base_wrench)
        s0 = -float(d_perp @ f_perp) / float(d_perp @ d_perp)
        wrench = prob.base_wrench + s0 * prob.direction
        ex = self.existence(ExistenceProblem(g, prob.bounds, wrench))
        if ex.feasible:
            return CapacityResult(
                OPTIMAL,
                self.name,
                ex.iterations,
                ex.solve_time,
                prob,
                s0,
                ex.force,
                "the direction is not in the range of G: only one s is possible",
            )
        return CapacityResult(INFEASIBLE, self.name, ex.iterations, ex.solve_time, prob, -np.inf, None, ex.message)


class MaxdetSolver:
    """MAXDET for one grasp, built once and solved many times (a control loop, a sweep).

    ``min w^T x - ln det P(x)`` s.t. ``G x = F``, ``A x <= b``: the grasp, the bound rows ``A``
    (of ``template.bounds``) and the weights are fixed; ``solve`` takes a new wrench ``F`` and,
    optionally, new bounds with the same rows. The arrays of the primal-dual method are built
    once; with ``warm_start`` each solve starts from the last one's primal-dual point (its slacks
    and duals lifted off the boundary), which saves about half the iterations when ``F`` moves
    little. A solve that does not converge is handed to ``NativeSolver.optimization``, which
    classifies it (infeasible, no interior, unbounded). Same API as the cvxpy backend's
    ``ParametrizedMaxdet``.
    """

    def __init__(
        self,
        template: OptimizationProblem,
        kernel: str = "auto",
        warm_start: bool = True,
        solver: NativeSolver | None = None,
    ) -> None:
        if template.objective != "maxdet":
            raise InvalidInputError("objective", template.objective, "MaxdetSolver needs 'maxdet'")
        self.template = template
        self.kernel = _maxdet.resolve_kernel(kernel)
        self.warm_start = bool(warm_start)
        self.solver = solver or NativeSolver(kernel=self.kernel)
        g = template.grasp
        A, b, _ = template.inequalities
        self.A = A
        self._b = np.array(b, dtype=float)
        shape = _maxdet.grasp_shape(g)
        self._shape = shape
        n = 4 * g.k
        self._layout = _maxdet.bound_layout(A, shape.index, n)
        self._U_W = g._svd[0][:, : g.rank].T * g.row_weights[None, :]
        self._w = np.zeros(n)
        self._w[shape.index] = template.weight_vector
        self._set_b(self._b)
        self._pinv = g.pseudo_inverse
        self._degree = float(g.cones.degree)
        self._batch = _maxdet.build_batch([template], np.ones(1), [self._split])
        self._cold = _maxdet.initial_state(self._batch, np.zeros_like(self._batch.w))
        self._state: _maxdet.MaxdetState | None = None
        self._state_scale = 1.0
        self.message = ""

    @property
    def n_rows(self) -> int:
        """Number of bound rows (the length of ``b``)."""
        return int(self.A.shape[0])

    def _set_b(self, b: np.ndarray) -> None:
        self._b = np.array(b, dtype=float)
        self._split = self._layout.split(self._b)
        finite = np.abs(self._b[np.isfinite(self._b)])
        self._bmax = float(finite.max()) if finite.size else 0.0

    def reset(self) -> None:
        """Forget the last solution: the next solve starts cold."""
        self._state = None

    def solve_arrays(
        self, wrench: np.ndarray, b: np.ndarray | None = None
    ) -> tuple[str, np.ndarray | None, float, int]:
        """Solve for raw arrays: ``(status, x or None, objective, iterations)``."""
        F = np.asarray(wrench, dtype=float).reshape(6)
        g = self.template.grasp
        if b is not None:
            b = np.asarray(b, dtype=float)
            if b.shape != (self.n_rows,):
                raise InvalidInputError("b", b.shape, f"must have {self.n_rows} entries")
            if not np.array_equal(b, self._b):
                self._set_b(b)
        self.message = ""
        if not g.in_range(F):
            self.message = "the wrench is not in the range of G"
            return INFEASIBLE, None, np.nan, 0
        x0 = self._pinv @ F
        scale = max(float(np.abs(x0).max()), self._bmax) or 1.0
        batch = self._batch
        lo, hi, _, bg = self._split
        batch.w[0] = self._w * scale
        batch.Fr[0] = (self._U_W @ F) / scale
        batch.lo[0] = lo / scale
        batch.hi[0] = hi / scale
        batch.bg[0] = bg / scale
        mode = _maxdet.COLD
        state = self._state
        if self.warm_start and state is not None:
            ratio = self._state_scale / scale  # primal values scale by ratio, duals by 1 / ratio
            if ratio != 1.0:
                for a in (state.x, state.s_hi, state.s_lo, state.s_g):
                    a *= ratio
                for a in (state.nu, state.z_hi, state.z_lo, state.z_g):
                    a /= ratio
            mode = _maxdet.WARM_STATE
        else:
            state = self._cold
        state, iterations, codes, obj = _maxdet.solve(batch, state, self.kernel, mode)
        x = state.x[0, self._shape.index] * scale
        cones = g.cones
        if (
            codes[0] == _maxdet.CONVERGED
            and np.isfinite(obj[0])
            and _strictly_inside(cones.C[None], cones.D[None], x[None])[0]
        ):
            self._state, self._state_scale = state, scale
            # ln det P(scale x~) = ln det P(x~) + degree ln(scale)
            return OPTIMAL, x, float(obj[0]) - self._degree * math.log(scale), int(iterations[0])
        self._state = None
        r = self.solver.optimization(self._problem(F, self._b))
        self.message = r.message
        return r.status, r.force, r.objective, int(iterations[0]) + r.iterations

    def _problem(self, wrench: np.ndarray, b: np.ndarray) -> OptimizationProblem:
        """The problem with the template's rows ``A`` and this ``b`` (set as its inequalities)."""
        t = self.template
        problem = OptimizationProblem(t.grasp, t.bounds, wrench, t.weights, "maxdet")
        A, b0, labels = t.inequalities
        if not np.array_equal(b, b0):
            problem.__dict__["inequalities"] = (A, np.array(b, dtype=float), labels)
        return problem

    def solve(self, wrench: np.ndarray, bounds: Bounds | None = None) -> OptimizationResult:
        """Solve for ``wrench`` and, optionally, new ``bounds`` with the same rows ``A``."""
        started = time.perf_counter()
        t = self.template
        problem = OptimizationProblem(
            t.grasp, t.bounds if bounds is None else bounds, np.asarray(wrench, dtype=float), t.weights, "maxdet"
        )
        A, b, _ = problem.inequalities
        if bounds is not None and (A.shape != self.A.shape or not np.array_equal(A, self.A)):
            raise InvalidInputError(
                "bounds", "...", "must have the same rows A x <= b as the template; build a new MaxdetSolver"
            )
        status, x, objective, iterations = self.solve_arrays(problem.wrench, b)
        return OptimizationResult(
            status,
            self.solver.name,
            iterations,
            time.perf_counter() - started,
            problem,
            objective,
            x,
            None,
            self.message,
        )


class MaxdetBatchSolver:
    """MAXDET for many grasps of one shape (models, rank, bound layout), built once.

    ``solve_arrays(wrenches)`` solves all of them in one call of the kernel (in parallel over the
    problems with numba): the throughput case (a sweep over postures, many objects, a policy's
    batch). Problems that the primal-dual method does not settle go to
    ``NativeSolver.optimization_batch``, which classifies them.
    """

    def __init__(
        self,
        templates: Sequence[OptimizationProblem],
        kernel: str = "auto",
        warm_start: bool = False,
        solver: NativeSolver | None = None,
    ) -> None:
        templates = list(templates)
        if not templates:
            raise InvalidInputError("templates", [], "needs at least one problem")
        keys = {_maxdet_key(t) for t in templates}
        if len(keys) != 1:
            raise InvalidInputError("templates", len(keys), "must share contact models, rank of G and bound layout")
        if templates[0].objective != "maxdet":
            raise InvalidInputError("objective", templates[0].objective, "MaxdetBatchSolver needs 'maxdet'")
        self.templates = templates
        self.kernel = _maxdet.resolve_kernel(kernel)
        self.warm_start = bool(warm_start)
        self.solver = solver or NativeSolver(kernel=self.kernel)
        g0 = templates[0].grasp
        shape = _maxdet.grasp_shape(g0)
        self._shape = shape
        n = 4 * g0.k
        B = len(templates)
        self._A = [t.inequalities[0] for t in templates]
        self._b = np.array([t.inequalities[1] for t in templates]).reshape(B, -1)
        self._layouts = [_maxdet.bound_layout(A, shape.index, n) for A in self._A]
        self._splits = [lay.split(b) for lay, b in zip(self._layouts, self._b)]
        finite = np.where(np.isfinite(self._b), np.abs(self._b), 0.0)
        self._bmax = finite.max(axis=1, initial=0.0)
        self._pinv = np.array([t.grasp.pseudo_inverse for t in templates])
        self._G = np.array([t.grasp.G for t in templates])
        self._rw = np.array([t.grasp.row_weights for t in templates])
        self._U_W = np.array([t.grasp._svd[0][:, : g0.rank].T * t.grasp.row_weights[None, :] for t in templates])
        self._w = np.zeros((B, n))
        self._w[:, shape.index] = np.array([t.weight_vector for t in templates])
        self._degree = np.array([float(t.grasp.cones.degree) for t in templates])
        self._cones = (np.stack([t.grasp.cones.C for t in templates]), np.stack([t.grasp.cones.D for t in templates]))
        self._batch = _maxdet.build_batch(templates, np.ones(B), self._splits)
        self._lo = self._batch.lo.copy()
        self._hi = self._batch.hi.copy()
        self._bg = self._batch.bg.copy()
        self._cold = _maxdet.initial_state(self._batch, np.zeros_like(self._batch.w))
        self._state: _maxdet.MaxdetState | None = None
        self._state_scale = np.ones(B)

    @property
    def size(self) -> int:
        return len(self.templates)

    def solve_arrays(
        self, wrenches: np.ndarray, b: np.ndarray | None = None
    ) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
        """Solve every problem for its wrench (``(B, 6)``) and optional new ``b`` (``(B, rows)``):
        ``(statuses, X (B, m) with NaN rows where no force, objectives, iterations)``."""
        B = self.size
        F = np.asarray(wrenches, dtype=float).reshape(B, 6)
        batch = self._batch
        if b is not None:
            b = np.asarray(b, dtype=float).reshape(self._b.shape)
            for i in np.flatnonzero(np.any(b != self._b, axis=1)):
                self._b[i] = b[i]
                lo, hi, _, bg = self._layouts[i].split(b[i])
                self._lo[i], self._hi[i], self._bg[i] = lo, hi, bg
            finite = np.where(np.isfinite(self._b), np.abs(self._b), 0.0)
            self._bmax = finite.max(axis=1, initial=0.0)
        X0 = np.einsum("bmk,bk->bm", self._pinv, F)
        residual = self._rw * (F - np.einsum("bkm,bm->bk", self._G, X0))
        in_range = np.linalg.norm(residual, axis=1) <= 1e-9 * np.maximum(np.linalg.norm(self._rw * F, axis=1), 1e-300)
        scale = np.maximum(np.abs(X0).max(axis=1), self._bmax)
        scale = np.where(scale > 0, scale, 1.0)
        batch.w[:] = self._w * scale[:, None]
        batch.Fr[:] = np.einsum("brk,bk->br", self._U_W, F) / scale[:, None]
        batch.lo[:] = self._lo / scale[:, None]
        batch.hi[:] = self._hi / scale[:, None]
        batch.bg[:] = self._bg / scale[:, None]
        if self.warm_start and self._state is not None:
            state = self._state
            ratio = self._state_scale / scale
            for a in (state.x, state.s_hi, state.s_lo, state.s_g):
                a *= ratio[:, None]
            for a in (state.nu, state.z_hi, state.z_lo, state.z_g):
                a /= ratio[:, None]
            modes = np.where(self._converged, _maxdet.WARM_STATE, _maxdet.COLD)
        else:
            state = self._cold
            modes = _maxdet.COLD
        state, iterations, codes, obj = _maxdet.solve(batch, state, self.kernel, modes)
        X = state.x[:, self._shape.index] * scale[:, None]
        C, D = self._cones
        converged = (codes == _maxdet.CONVERGED) & in_range & np.isfinite(obj) & _strictly_inside(C, D, X)
        self._state, self._state_scale, self._converged = state, scale, converged
        objective = obj - self._degree * np.log(scale)
        statuses = [OPTIMAL] * B
        rest = np.flatnonzero(~converged)
        if rest.size:
            problems = []
            for i in rest:
                t = self.templates[i]
                p = OptimizationProblem(t.grasp, t.bounds, F[i], t.weights, "maxdet")
                if not np.array_equal(self._b[i], t.inequalities[1]):
                    p.__dict__["inequalities"] = (t.inequalities[0], self._b[i].copy(), t.inequalities[2])
                problems.append(p)
            for i, r in zip(rest, self.solver.optimization_batch(problems)):
                statuses[i] = r.status
                X[i] = np.nan if r.force is None else r.force
                objective[i] = r.objective
                iterations[i] += r.iterations
        return statuses, X, objective, iterations


def _maxdet_key(p: OptimizationProblem) -> tuple:
    A, _, _ = p.inequalities
    box = (A != 0).sum(axis=1) == 1
    box &= np.abs(A).max(axis=1, initial=0.0) == 1.0
    return (p.grasp.models, p.grasp.rank, A.shape[0], int((~box).sum()))


def _capacity_without_interior(prob: CapacityProblem, iterations: int, elapsed: float) -> CapacityResult:
    """The feasible set has no interior (the capacity is often 0: the direction leaves the
    cones' image at once): a barrier method cannot walk on it, so ask the conic solver."""
    note = "no interior for the barrier method"
    try:
        from ..cvxpy_backend import CvxpySolver

        r = CvxpySolver().capacity(prob)
    except ImportError:
        return CapacityResult(NO_INTERIOR, "native", iterations, elapsed, prob, np.nan, None, f"{note}; install cvxpy")
    return CapacityResult(
        r.status,
        "cvxpy",
        iterations + r.iterations,
        elapsed + r.solve_time,
        prob,
        r.capacity,
        r.force,
        f"{note}: solved with cvxpy (Clarabel)",
    )


def _strictly_inside(C: np.ndarray, D: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Per problem: is every arrow piece ``s > |u|`` at ``X`` (B, m)? C (B, np, m), D (B, np, 3, m)."""
    s = np.einsum("bjm,bm->bj", C, X)
    u = np.einsum("bjam,bm->bja", D, X)
    with np.errstate(invalid="ignore"):
        return np.all(s - np.linalg.norm(u, axis=2) > 0, axis=1) & np.all(np.isfinite(X), axis=1)


def _acceptable_maxdet(problem: OptimizationProblem, x: np.ndarray, value: float) -> bool:
    """A MAXDET answer is kept only if finite, strictly inside the cones, in equilibrium and
    within the bounds (tolerances relative to the force scale)."""
    if not (np.isfinite(value) and np.all(np.isfinite(x))):
        return False
    g = problem.grasp
    scale = max(float(np.abs(x).max()), float(np.abs(problem.wrench).max()), 1e-300)
    cones = g.cones
    inside = cones.C @ x - np.linalg.norm(np.einsum("jam,m->ja", cones.D, x), axis=1)
    if np.any(inside <= 0):
        return False
    if np.linalg.norm(g.G @ x - problem.wrench) > 1e-8 * scale * max(1.0, g.length_scale):
        return False
    A, b, _ = problem.inequalities
    return not A.size or bool(np.all(A @ x - b <= 1e-9 * max(scale, float(np.abs(b).max()))))


def objective_value(problem: OptimizationProblem, x: np.ndarray) -> float:
    """``w^T x - ln det P(x)`` (maxdet) or ``w^T x`` (linear), from the closed forms."""
    value = float(problem.weight_vector @ x)
    if problem.objective == "maxdet":
        cones = problem.grasp.cones  # every arrow piece at once: (q - 2) ln s + ln(s^2 - |u|^2)
        s = cones.C @ x
        u = np.einsum("jam,m->ja", cones.D, x)
        delta = s * s - np.einsum("ja,ja->j", u, u)
        if np.any(s <= 0) or np.any(delta <= 0):
            return np.inf
        value -= float(np.sum((cones.q - 2) * np.log(s) + np.log(delta)))
    return value


def _closure_basis(grasp: Grasp) -> tuple[np.ndarray, np.ndarray, bool]:
    """``x = x0 + N z`` spanning ``{G x = 0, sum of normal components = 1}`` (cached on the grasp).

    Returns x0, N and whether the normalization can be met at all.
    """
    cached = grasp.__dict__.get("_closure_basis")
    if cached is not None:
        return cached
    m = grasp.m
    E = np.zeros(m)
    E[grasp.normal_index] = 1.0
    M = np.vstack([grasp.row_weights[:, None] * grasp.G, E])
    U, sv, Vt = np.linalg.svd(M)
    r = int(np.sum(sv > grasp.rank_rtol * sv[0]))
    rhs = np.zeros(7)
    rhs[-1] = 1.0
    x0 = Vt[:r].T @ ((U[:, :r].T @ rhs) / sv[:r])
    basis = (x0, Vt[r:].T, bool(np.linalg.norm(M @ x0 - rhs) < 1e-8))
    grasp.__dict__["_closure_basis"] = basis  # a Grasp is immutable: safe to memoize
    return basis


def _closure_dim(grasp: Grasp) -> int:
    return _closure_basis(grasp)[1].shape[1]


def _grouped(problems, solve_group, key):
    """Solve problems in groups of identical shape, returning results in input order."""
    groups: dict = {}
    for i, p in enumerate(problems):
        groups.setdefault(key(p), []).append(i)
    results: list = [None] * len(problems)
    for indices in groups.values():
        for i, r in zip(indices, solve_group([problems[i] for i in indices])):
            results[i] = r
    return results
