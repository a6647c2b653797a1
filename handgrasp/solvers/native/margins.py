"""Phase I of the native solver: the margins ``t*`` of force closure, existence and capacity.

``max t`` s.t. ``P(x) >= t I`` (and the bound slacks ``>= t``) by path following on ``tau``
(``min -tau t + B(v)``), from a strictly feasible start one unit below every slack. Its
central path also yields the dual certificate of a "no" (``certificates.py``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...core.cones import arrow_margin
from ...core.grasp import Grasp
from ...core.problems import ExistenceProblem
from .barrier import Barrier, build_barrier, newton_center
from .constants import (
    CENTERING_SLACK,
    GAP_FALLBACK,
    GAP_TOL,
    LOOSE_NEWTON_TOL,
    NEWTON_TOL,
    PATH_MU,
    PULL,
    UNBOUNDED_LIMIT,
    run_in_parallel,
)
from .maxdet import compiled_available, scale_of
from .memo import on_grasp, per_object
from .parallel_svd import stacked_svd


def initial_margin_point(bar: Barrier, p: int) -> np.ndarray:
    """``v = (0, t0)`` with ``t0`` one unit below every slack: strictly feasible."""
    B = bar.s0.shape[0]
    v = np.zeros((B, p + 1))
    s, u, r = bar.s0, bar.u0, bar.r0  # the pieces at v = 0
    slack = np.min(arrow_margin(s, u), axis=1)
    if r.shape[1]:
        slack = np.minimum(slack, np.min(r, axis=1))
    v[:, -1] = slack - 1.0
    return v


@dataclass
class MarginRun:
    v: np.ndarray
    t: np.ndarray
    tau: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    unbounded: np.ndarray


def maximize_margin(
    bar: Barrier,
    p: int,
    stop_when_positive: bool = False,
    gap_tol: float = GAP_TOL,
    mu: float = 10.0,
    max_outer: int = 60,
    kernel: str = "numpy",
    max_iter: int = 100,
    start: np.ndarray | None = None,
    capped: bool = False,
    primal_dual: bool | None = None,
) -> MarginRun:
    """Phase I: ``max t`` by path following ``min -tau t + B(v)``; ``tau`` per problem.

    kernel ``numba`` and a single problem: the whole path compiled
    (``barrier_kernels.maximize_margin_one``, the same iteration); else the loop below, with the
    centering of ``kernel``. start: ``initial_margin_point(bar, p)`` when already known (copied).
    capped: the last linear row is the cap ``t <= r0[-1]`` (existence); a centered point whose
    own margin (every other slack plus ``t``) reaches the cap proves ``t* = cap``, and the run
    stops there with ``t`` set to the cap. primal_dual (with ``numba``; None: unless
    ``stop_when_positive``): the primal-dual method first (:data:`PRIMAL_DUAL`), to the optimum,
    the path where it does not converge (or, for ``stop_when_positive``, where its ``t`` is not
    positive); the path alone when False.
    """
    v = initial_margin_point(bar, p) if start is None else start.copy()
    if primal_dual is None:
        primal_dual = not stop_when_positive
    if kernel == "numba" and PRIMAL_DUAL and primal_dual:
        run, accepted = _maximize_margin_primal_dual(bar, v, gap_tol, capped, stop_when_positive, max_iter)
        rest = np.flatnonzero(~accepted)
        if rest.size:  # what the primal-dual method did not answer, the path answers
            other = maximize_margin(
                bar.take(rest), p, stop_when_positive=stop_when_positive, gap_tol=gap_tol, mu=mu,
                max_outer=max_outer, kernel=kernel, max_iter=max_iter, start=v[rest], capped=capped,
                primal_dual=False,
            )  # fmt: skip
            for name in ("v", "t", "tau", "iterations", "converged", "unbounded"):
                getattr(run, name)[rest] = getattr(other, name)
        return run
    if kernel == "numba" and COMPILED_PATH:
        return _maximize_margin_compiled(bar, v, stop_when_positive, gap_tol, mu, max_outer, max_iter, capped)
    return _maximize_margin_loop(bar, v, stop_when_positive, gap_tol, mu, max_outer, kernel, max_iter, capped)


#: Whether :func:`maximize_margin` asks the primal-dual method first (``pd_kernels``, numba):
#: its answers where it converges, the path's elsewhere (a switch for tests and benchmarks).
PRIMAL_DUAL = True
#: Iterations of the primal-dual method before the path takes over.
PRIMAL_DUAL_MAX_ITER = 50


@functools.lru_cache(maxsize=64)
def _conic_layout(q_bytes: bytes, nl: int):
    """Where the pieces and rows of a barrier go in the conic form (per block sizes, rows)."""
    q = np.frombuffer(q_bytes, dtype=float).astype(np.int64)
    npc = q.size
    dim = np.concatenate([q, np.ones(nl, dtype=np.int64)])
    off = np.concatenate([[0], np.cumsum(dim)[:-1]]).astype(np.int64)
    pieces, comps = np.nonzero(np.arange(3)[None, :] < (q - 1)[:, None])
    return dim, off, off[:npc], pieces, comps, off[pieces] + 1 + comps, off[npc:], int(dim.sum())


#: ``G`` of single-problem barriers, kept per (``Sv``, ``Uv``, ``Rv``) object: those arrays are
#: built once per grasp (and bound rows) and never written (the oldest dropped beyond this).
_G_CACHE_SIZE = 64
_g_cache: dict = {}


def conic_form(bar: Barrier) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The margin problems of ``bar`` as conic programs ``h - G v in K`` (``pd_kernels``):
    each arrow piece of size ``q`` a second-order cone of dimension ``q`` (``(s, u_1..u_{q-1})``;
    a 1 x 1 piece the half-line ``s >= 0``), then one half-line per linear row. Returns
    ``G (B, m, p)``, ``h (B, m)`` and the cones' offsets and dimensions."""
    B, _, p = bar.Sv.shape
    if B == 1 and compiled_available():  # one compiled call: the same copies and negations
        from . import setup_kernels as _setup

        args = (bar.s0[0], bar.Sv[0], bar.u0[0], bar.Uv[0], bar.q, bar.r0[0], bar.Rv[0])
        _, h1, off1, dim1 = _setup.conic_form_one(*args, False)
        G1 = per_object(
            _g_cache, (bar.Sv, bar.Uv, bar.Rv), lambda: _setup.conic_form_one(*args, True)[0][None], _G_CACHE_SIZE
        )
        return G1, h1[None], off1, dim1
    dim, off, rows_s, pieces, comps, rows_u, rows_l, m = _conic_layout(
        np.ascontiguousarray(bar.q, dtype=float).tobytes(), bar.r0.shape[1]
    )

    def make_g() -> np.ndarray:
        G = np.empty((B, m, p))
        G[:, rows_s] = -bar.Sv
        G[:, rows_u] = -bar.Uv[:, pieces, comps]
        G[:, rows_l] = bar.Rv
        return G

    G = per_object(_g_cache, (bar.Sv, bar.Uv, bar.Rv), make_g, _G_CACHE_SIZE) if B == 1 else make_g()
    h = np.empty((B, m))
    h[:, rows_s] = bar.s0
    h[:, rows_u] = bar.u0[:, pieces, comps]
    h[:, rows_l] = bar.r0
    return G, h, off, dim


def _maximize_margin_primal_dual(
    bar: Barrier, v: np.ndarray, gap_tol: float, capped: bool, positive: bool, max_iter: int
):
    """Every problem by the primal-dual method from ``v`` (strictly feasible). Returns the run
    and which problems it answered: converged (and polished), for ``positive`` with ``t > 0``.
    A capped existence run answers a "no" (``t < 0``) too: its end is the path's last central
    point, as the path's own, and the certificate is taken from there
    (``certificates.central_path_certificate``). A point whose own margin reaches the cap
    proves ``t* = cap`` (:func:`reaches_cap`): ``t`` is set to it.
    At most ``min(PRIMAL_DUAL_MAX_ITER, max_iter)`` iterations (a solver limited to a few
    steps is limited here too)."""
    from . import pd_kernels as _pd

    G, h, off, dim = conic_form(bar)
    B, m, p = G.shape
    c = np.zeros(p)
    c[-1] = -1.0
    start = np.asarray(v, dtype=float)
    v = start.copy()  # where the method fails, the path starts from the given v
    s, z = np.empty((B, m)), np.empty((B, m))
    codes = np.zeros(B, dtype=np.int64)
    its = np.zeros(B, dtype=np.int64)
    run = _pd.solve_conic_batch if run_in_parallel(B) else _pd.solve_conic_serial
    limit = min(PRIMAL_DUAL_MAX_ITER, int(max_iter))
    stop = _pd.STOP_CAP if capped else (_pd.STOP_POSITIVE if positive else _pd.STOP_OPTIMUM)
    run(G, h, c, off, dim, v, s, z, float(gap_tol), limit, UNBOUNDED_LIMIT, stop, codes, its)
    if B == 1:  # on scalars, with the compiled twins of the cap check and the polish
        return _primal_dual_one(
            bar, v, start, codes[0] == _pd.CONVERGED, int(its[0]), gap_tol, capped, positive, max_iter
        )
    accepted = codes == _pd.CONVERGED
    if capped:  # first the cap: a point that reaches it proves t* = cap, however low its own t
        at_cap = accepted & reaches_cap(bar, v)
        v[at_cap, -1] = bar.r0[at_cap, -1]
    if positive:
        accepted &= v[:, -1] > 0
    # the path's own end: its central point at its last tau, from the method's point (a few
    # Newton steps). The answer is then the path's to the centering tolerance, a smooth function
    # of the data (finite differences of a margin see no jumps from where an iteration stopped).
    # A run for a first positive t (the capacity's phase I) needs only its strictly feasible point.
    # Where the polish fails from the method's point (on the boundary in floating point), it runs
    # once more from 1 / tau of the way back to the start (barrier_kernels.polish_one, the same
    # arithmetic)
    polish = accepted & ~at_cap if capped else (np.zeros(B, dtype=bool) if positive else accepted.copy())
    if np.any(polish):
        tau = last_tau(bar.degree, gap_tol)
        c = np.zeros_like(v)
        c[:, -1] = -1.0
        back = v.copy()
        v, _, centered = newton_center(
            bar, v, c, tau, 1.0, polish, tol=NEWTON_TOL, max_iter=max_iter, kernel="numba", full_steps=True
        )
        retry = polish & ~centered
        if np.any(retry):
            v[retry] = back[retry] + (start[retry] - back[retry]) / tau
            v, _, again = newton_center(
                bar, v, c, tau, 1.0, retry, tol=NEWTON_TOL, max_iter=max_iter, kernel="numba", full_steps=True
            )
            centered |= retry & again
        accepted &= centered | ~polish
    out = MarginRun(v, v[:, -1].copy(), np.full(B, np.nan), its.astype(int), accepted.copy(), np.zeros(B, dtype=bool))
    return out, accepted


@functools.lru_cache(maxsize=256)
def last_tau(degree: float, gap_tol: float) -> float:
    """The path's last ``tau`` (``1, mu, mu^2, ...`` until ``degree / tau <= gap_tol``)."""
    tau = 1.0
    while degree / tau > gap_tol:
        tau *= PATH_MU
    return tau


def _primal_dual_one(bar, v, start, accepted: bool, iterations: int, gap_tol, capped: bool, positive: bool, max_iter):
    """The end of :func:`_maximize_margin_primal_dual` for one problem, on scalars (the same
    decisions, the same compiled cap check and polish; ``start``: the method's start)."""
    from . import barrier_kernels as _kernels

    at_cap = False
    if capped:
        at_cap = accepted and bool(
            _kernels.reaches_cap_one(bar.s0[0], bar.Sv[0], bar.u0[0], bar.Uv[0], bar.r0[0], bar.Rv[0], v[0])
        )
        if at_cap:
            v[0, -1] = bar.r0[0, -1]
    if positive:
        accepted = accepted and v[0, -1] > 0
    if accepted and not at_cap and not positive:  # the polish (see _maximize_margin_primal_dual)
        tau = last_tau(bar.degree, gap_tol)
        c = np.zeros(v.shape[1])
        c[-1] = -1.0
        accepted = _kernels.polish_one(
            bar.s0[0], bar.Sv[0], bar.u0[0], bar.Uv[0], bar.q, bar.r0[0], bar.Rv[0], bar.c0[0], v[0], start[0], c,
            tau, NEWTON_TOL, int(max_iter),
        )  # fmt: skip
    out = MarginRun(
        v, v[:, -1].copy(), np.full(1, np.nan), np.array([iterations]), np.array([accepted]), np.zeros(1, dtype=bool)
    )
    return out, np.array([accepted])


def reaches_cap(bar: Barrier, v: np.ndarray) -> np.ndarray:
    """Per problem: does the point ``v`` have every slack but the cap row's at least the cap
    ``r0[-1]`` once its ``t`` is added back (``P(x) >= cap I`` and every bound slack ``>= cap``)?"""
    s, u, r = bar.pieces(v)
    own = np.min(arrow_margin(s, u), axis=1)
    if r.shape[1] > 1:
        own = np.minimum(own, np.min(r[:, :-1], axis=1))
    return own + v[:, -1] >= bar.r0[:, -1]


#: Whether :func:`maximize_margin` runs a single problem's path compiled with ``kernel="numba"``
#: (a switch for tests and benchmarks of the loop it replaces).
COMPILED_PATH = True


def _maximize_margin_compiled(
    bar: Barrier,
    v: np.ndarray,
    stop_when_positive: bool,
    gap_tol: float,
    mu: float,
    max_outer: int,
    max_iter: int,
    capped: bool,
) -> MarginRun:
    """Every problem's whole path compiled (``barrier_kernels.maximize_margin_one``): the same
    answer for a problem alone or in a batch, bit for bit; many problems run in parallel."""
    from . import barrier_kernels as _kernels

    v = np.ascontiguousarray(v, dtype=float)
    B = v.shape[0]
    options = (float(bar.degree), bool(stop_when_positive), float(gap_tol), float(mu), int(max_outer), int(max_iter))
    if B == 1:
        tau, iterations, converged, unbounded = _kernels.maximize_margin_one(
            bar.s0[0], bar.Sv[0], bar.u0[0], bar.Uv[0], bar.q, bar.r0[0], bar.Rv[0], bar.c0[0], v[0],
            *options, bool(capped),
        )  # fmt: skip
        return MarginRun(
            v,
            v[:, -1].copy(),
            np.array([tau]),
            np.array([iterations], dtype=int),
            np.array([converged], dtype=bool),
            np.array([unbounded], dtype=bool),
        )
    taus = np.zeros(B)
    its = np.zeros(B, dtype=np.int64)
    conv = np.zeros(B, dtype=np.bool_)
    unb = np.zeros(B, dtype=np.bool_)
    run = _kernels.maximize_margin_batch if run_in_parallel(B) else _kernels.maximize_margin_serial
    arrays = [np.ascontiguousarray(a) for a in (bar.s0, bar.Sv, bar.u0, bar.Uv, bar.q, bar.r0, bar.Rv, bar.c0)]
    run(*arrays, v, *options, bool(capped), taus, its, conv, unb)
    return MarginRun(v, v[:, -1].copy(), taus, its.astype(int), conv, unb)


def _maximize_margin_loop(
    bar: Barrier,
    v: np.ndarray,
    stop_when_positive: bool,
    gap_tol: float,
    mu: float,
    max_outer: int,
    kernel: str,
    max_iter: int,
    capped: bool,
) -> MarginRun:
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
        v, steps, ok = newton_center(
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
        if capped:  # a point with every slack >= cap proves t* = cap (centered or not)
            at_cap = active & ~finished & reaches_cap(bar, v)
            v[at_cap, -1] = bar.r0[at_cap, -1]
            converged[at_cap] = True
            finished |= at_cap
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
    return MarginRun(v, v[:, -1].copy(), taus, iterations, converged, unbounded)


#: The normalization ``sum of normal components = 1`` restricted to the null space of ``G``
#: (``|V^T E|`` relative to ``|E|``) below which the closure basis comes from an SVD of the stacked
#: rows (which decides reachability with the rank tolerance).
CLOSURE_NORMALIZATION_RTOL = 1e-6


def closure_basis(grasp: Grasp) -> tuple[np.ndarray, np.ndarray, bool]:
    """``x = x0 + N z`` spanning ``{G x = 0, sum of normal components = 1}`` (cached on the grasp).

    Returns x0, N and whether the normalization can be met at all.
    """
    return on_grasp(grasp, "_closure_basis", _closure_basis_one)


def _closure_basis_one(grasp: Grasp) -> tuple[np.ndarray, np.ndarray, bool]:
    """One grasp's basis: compiled (``setup_kernels.closure_basis_one``) where numba is
    installed, else the stacked NumPy of :func:`_closure_bases`; the SVD route where the
    normalization is barely reachable."""
    if not compiled_available():
        return _closure_bases([grasp])[0]
    from . import setup_kernels as _setup

    normal = grasp.normal_index
    x0, N, norm_a = _setup.closure_basis_one(grasp.null_space, normal)
    if norm_a > CLOSURE_NORMALIZATION_RTOL * math.sqrt(normal.size):
        return x0, N, True
    E = np.zeros(grasp.m)
    E[normal] = 1.0
    return _closure_basis_svd(grasp, E)


def closure_one(grasp: Grasp) -> tuple:
    """One grasp's force-closure basis (:func:`closure_basis`) and phase I barrier on it
    (``setup_kernels.closure_barrier_one``): ``x0, N, feasible, s0, Sv, u0, Uv, v0, q``, kept on
    the grasp (nothing downstream writes into them); with numba only."""
    return on_grasp(grasp, "_closure_one", _closure_one)


def _closure_one(grasp: Grasp) -> tuple:
    from . import setup_kernels as _setup

    x0, N, feasible = closure_basis(grasp)
    cones = grasp.cones
    return (x0, N, feasible, *_setup.closure_barrier_one(x0, N, cones.C, cones.D), cones.q.astype(float))


def prime_closure_bases(grasps: Sequence[Grasp]) -> None:
    """:func:`closure_basis` of many grasps at once, kept on each: one stacked SVD per number of
    components and stacked reflections per (models, rank), the same numbers, to the bit, as
    each grasp alone (the operations are the same, applied to a stack)."""
    todo = [g for g in grasps if "_closure_basis" not in g.__dict__]
    if len(todo) < 2:
        return
    prime_svds(todo)
    if compiled_available():  # one compiled call per grasp (closure_basis) costs less than stacking
        return
    groups: dict[tuple, list[Grasp]] = {}
    for g in todo:
        groups.setdefault((g.models, g.rank), []).append(g)
    for group in groups.values():
        for g, basis in zip(group, _closure_bases(group)):
            g.__dict__["_closure_basis"] = basis


def prime_svds(grasps: Sequence[Grasp]) -> None:
    """Each grasp's SVD of ``W G`` (``Grasp._svd``) by one stacked SVD per number of components
    (LAPACK runs per matrix either way: the same factors, to the bit)."""
    groups: dict[int, list[Grasp]] = {}
    for g in grasps:
        if "_svd" not in g.__dict__:
            groups.setdefault(g.m, []).append(g)
    for group in groups.values():
        if len(group) < 2:
            continue
        WG = np.array([g.row_weights[:, None] * g.G for g in group])
        U, sv, Vt = stacked_svd(WG)
        for i, g in enumerate(group):
            g.__dict__["_svd"] = (U[i], sv[i], Vt[i])


def _closure_bases(grasps: Sequence[Grasp]) -> list[tuple[np.ndarray, np.ndarray, bool]]:
    """The closure bases of grasps of one layout and rank, by stacked operations."""
    g0 = grasps[0]
    m = g0.m
    E = np.zeros(m)
    E[g0.normal_index] = 1.0
    # from the grasp's own null space V (no second SVD): the normalization restricted to it is
    # a = V^T E; x0 = V a / |a|^2 is the least-norm solution, and a Householder reflection of a
    # gives an orthonormal basis of the rest. Near a = 0 (the normalization barely reachable)
    # the SVD of the stacked rows (_closure_basis_svd) decides, with its rank tolerance
    V = np.array([g.null_space for g in grasps])  # (B, m, p)
    if V.shape[2] == 0:  # no internal force at all: the SVD route says whether x0 exists
        return [_closure_basis_svd(g, E) for g in grasps]
    a = np.matmul(E, V)  # (B, p)
    norm_a = np.sqrt(np.sum(a * a, axis=1))
    u = a.copy()
    u[:, 0] += np.copysign(norm_a, a[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        H = np.eye(a.shape[1]) - (2.0 / np.sum(u * u, axis=1))[:, None, None] * (u[:, :, None] * u[:, None, :])
        x0 = np.matmul(V, (a / (norm_a * norm_a)[:, None])[:, :, None])[:, :, 0]
    N = np.matmul(V, H[:, :, 1:])
    reachable = norm_a > CLOSURE_NORMALIZATION_RTOL * float(np.sqrt(E @ E))
    return [(x0[i], N[i], True) if reachable[i] else _closure_basis_svd(g, E) for i, g in enumerate(grasps)]


def _closure_basis_svd(grasp: Grasp, E: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    M = np.vstack([grasp.row_weights[:, None] * grasp.G, E])
    U, sv, Vt = np.linalg.svd(M)
    r = int(np.sum(sv > grasp.rank_rtol * sv[0]))
    rhs = np.zeros(7)
    rhs[-1] = 1.0
    x0 = Vt[:r].T @ ((U[:, :r].T @ rhs) / sv[:r])
    return x0, Vt[r:].T, bool(np.linalg.norm(M @ x0 - rhs) < 1e-8)


def closure_dim(grasp: Grasp) -> int:
    return closure_basis(grasp)[1].shape[1]


def existence_phase1(opts, problems: Sequence[ExistenceProblem], stop_when_positive: bool = False):
    """Phase I of existence problems of one shape, in scaled units: ``(run, scales, X0, N, A, b)``.

    opts: the solver options (``gap_tol``, ``kernel``, ``max_iter``).
    """
    if len(problems) == 1:
        return _existence_phase1_one(opts, problems[0], stop_when_positive)
    grasps = [p.grasp for p in problems]
    ineq = [p.inequalities for p in problems]
    X0 = np.array([g.particular_force(p.wrench) for g, p in zip(grasps, problems)])
    scales = np.array([scale_of(X0[i], ineq[i][1]) for i in range(len(problems))])
    X0 = X0 / scales[:, None]
    N = np.array([g.null_space for g in grasps])
    A = np.array([q[0] for q in ineq]).reshape(len(problems), -1, grasps[0].m)
    b = np.array([q[1] for q in ineq]).reshape(len(problems), -1) / scales[:, None]
    if opts.kernel == "numba":  # each problem by the compiled functions of a single question
        from . import setup_kernels as _setup

        C = np.stack([g.cones.C for g in grasps])
        D = np.stack([g.cones.D for g in grasps])
        s0, Sv, u0, Uv, r0, Rv, c0, start = _setup.existence_setup_batch(C, D, N, A, X0, b, 1.0 / scales, PULL)
        bar = Barrier(s0, Sv, u0, Uv, grasps[0].cones.q.astype(float), r0, Rv, c0, PULL)
        return _phase1(opts, bar, N.shape[2], stop_when_positive, start), scales, X0, N, A, b
    bar = build_barrier(grasps, X0, N, A, b, margin=True, t_cap=1.0 / scales, pull=PULL)
    return _phase1(opts, bar, N.shape[2], stop_when_positive, None), scales, X0, N, A, b


def _existence_parts(problem: ExistenceProblem, compiled: bool = True):
    """One problem's phase I arrays, each with a batch axis of one: ``s0, Sv, u0, Uv, r0, Rv,
    c0``, the start ``v`` (None without ``compiled``), ``X0, N, A, b``, then the scale and ``q``.
    What depends on the grasp alone, or on the grasp and the bound rows, is kept on the grasp.
    ``compiled``: the offsets and start by ``barrier_kernels.existence_start_one``, the function
    ``setup_kernels.existence_setup_batch`` runs per problem (the same bits); else by the NumPy
    lines of ``build_barrier`` (the same roundings, tested)."""
    g = problem.grasp
    A0, b0, _ = problem.inequalities
    fixed = _existence_fixed(g)
    C, D, q, N, Sv, Uv, c0 = fixed
    A, Rv = _existence_rows(g, fixed, A0)
    x0 = g.particular_force(problem.wrench)
    scale = scale_of(x0, b0)
    X0 = (x0 / scale)[None]
    b = (b0 / scale).reshape(1, -1)
    if compiled:
        from . import barrier_kernels as _kernels

        s0, u0, r0, start = _kernels.existence_start_one(C[0], D[0], A[0], X0[0], b[0], 1.0 / scale, N.shape[2])
    else:
        start = None
        s0 = np.einsum("bjm,bm->bj", C, X0)
        u0 = np.einsum("bjam,bm->bja", D, X0)
        r0 = np.concatenate([b - np.einsum("bkm,bm->bk", A, X0), np.array([[1.0 / scale]])], axis=1)
    return s0, Sv, u0, Uv, r0, Rv, c0, start, X0, N, A, b, scale, q


def _existence_phase1_one(opts, problem: ExistenceProblem, stop_when_positive: bool):
    """:func:`existence_phase1` of one problem, on the arrays of :func:`_existence_parts` (those a
    batch stacks)."""
    s0, Sv, u0, Uv, r0, Rv, c0, start, X0, N, A, b, scale, q = _existence_parts(problem, opts.kernel == "numba")
    bar = Barrier(s0, Sv, u0, Uv, q, r0, Rv, c0, PULL)
    return _phase1(opts, bar, N.shape[2], stop_when_positive, start), np.array([scale]), X0, N, A, b


def _phase1(opts, bar: Barrier, p: int, stop_when_positive: bool, start) -> MarginRun:
    """Phase I of existence barriers (the cap row last unless ``stop_when_positive``), the
    barrier and the start kept on the run for the certificates."""
    run = maximize_margin(
        bar,
        p,
        stop_when_positive=stop_when_positive,
        gap_tol=opts.gap_tol,
        kernel=opts.kernel,
        max_iter=opts.max_iter,
        start=start,
        capped=not stop_when_positive,
    )
    run.bar = bar  # type: ignore[attr-defined]
    run.start = start  # type: ignore[attr-defined]  # (None: the path's own start)
    return run


def _existence_fixed(g: Grasp):
    """The grasp-only pieces of the existence barrier (as ``build_barrier`` makes them, margin
    column included): ``C, D, q, N, Sv, Uv, c0`` for a batch of one."""
    return on_grasp(g, "_existence_fixed", _make_existence_fixed)


def _make_existence_fixed(g: Grasp):
    # the grasp's own read-only arrays with a batch axis of one (views: nothing writes into them)
    C = g.cones.C[None]
    D = g.cones.D[None]
    q = g.cones.q.astype(float)
    N = g.null_space[None]
    if compiled_available():
        from . import setup_kernels as _setup

        Sv, Uv, c0 = _setup.margin_maps_one(N[0], C[0], D[0], PULL)
        return C, D, q, N, Sv[None], Uv[None], c0[None]
    Sv = np.einsum("bjm,bmp->bjp", C, N)
    Uv = np.einsum("bjam,bmp->bjap", D, N)
    Sv = np.concatenate([Sv, -np.ones(Sv.shape[:2] + (1,))], axis=2)
    Uv = np.concatenate([Uv, np.zeros(Uv.shape[:3] + (1,))], axis=3)
    c0 = PULL * Sv.sum(axis=1)
    return C, D, q, N, Sv, Uv, c0


#: Bound layouts whose ``Rv`` is kept per grasp (the oldest are dropped beyond this).
_ROW_CACHE_SIZE = 8


def _existence_rows(g: Grasp, fixed, A0: np.ndarray):
    """``A`` (1, nl, m) and ``Rv`` (margin column and the ``t <= t_cap`` row included) for the
    bound rows ``A0``, cached on the grasp per ``A0`` object (read-only, shared by the problems
    of one ``Bounds``); other ``A0`` arrays are built afresh."""

    def make() -> tuple[np.ndarray, np.ndarray]:
        A = np.ascontiguousarray(A0, dtype=float).reshape(1, -1, g.m)  # a view where A0 already is
        if compiled_available():
            from . import setup_kernels as _setup

            return A, _setup.rows_map_one(A[0], fixed[3][0])[None]
        Rv = np.einsum("bkm,bmp->bkp", A, fixed[3])
        Rv = np.concatenate([Rv, np.ones(Rv.shape[:2] + (1,))], axis=2)
        row = np.zeros((1, 1, Rv.shape[2]))
        row[:, 0, -1] = 1.0
        return A, np.concatenate([Rv, row], axis=1)

    if A0.flags.writeable:  # only arrays that cannot change under the cache
        return make()
    return per_object(g.__dict__.setdefault("_existence_rows", {}), (A0,), make, _ROW_CACHE_SIZE)
