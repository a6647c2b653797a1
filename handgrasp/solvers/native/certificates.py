"""Farkas certificates of a native "no": no contact force exists (docs/concepts.md).

A certificate ``(y, nu)`` proves infeasibility when ``A^T nu - G^T y`` is in the dual cone and
``y.F - nu.b > 0`` (``core.results.Certificate.verify``). Two routes: the barrier gradients on
phase I's central path (cheap, accurate away from the boundary of feasibility), and a point
strictly inside the dual cones found by solving the bounded dual problem (near the boundary).
The native backend reports ``infeasible`` only with a certificate that verifies.
"""

from __future__ import annotations

import numpy as np

from ...core.cones import stack_cone_pieces
from ...core.grasp import Grasp
from ...core.problems import ExistenceProblem
from ...core.results import Certificate
from .barrier import Barrier, newton_center, take
from .constants import CERTIFICATE_ACCEPT_TOL, CERTIFICATE_TOL, PULL
from .margins import MarginRun, maximize_margin
from .maxdet import scale_of


def wrench_multipliers(grasp: Grasp, rhs: np.ndarray) -> np.ndarray:
    """``y`` with ``G^T y = rhs`` in least squares, from the grasp's kept SVD of ``W G``
    (``(W G)^T W^-1 y = G^T y``: ``W^-1 y = U_r S_r^-1 V_r^T rhs``, three small products instead
    of a LAPACK least-squares call, 60 us of a certificate's 370). The residual is ``lstsq``'s;
    only a rank-deficient grasp gets another of the least-squares solutions, which the
    certificate's verification judges alike."""
    U, s, Vt = grasp._svd
    r = grasp.rank
    return grasp.row_weights * (U[:, :r] @ ((Vt[:r] @ rhs) / s[:r]))


def central_path_duals(
    bar: Barrier, v: np.ndarray, tau: np.ndarray, C: np.ndarray, D: np.ndarray, A: np.ndarray, nl: int
) -> tuple[np.ndarray, np.ndarray]:
    """Dual estimates on the central path: cone duals mapped to x-space and bound duals.

    sigma_j = grad f_j / tau (in each second-order cone), nu_k = 1 / (tau r_k).
    Returns ``s_x = sum_j (c_j sigma_js + D_j^T sigma_ju)`` (B, m) and ``nu`` (B, nl).
    """
    s, u, r = bar.pieces(v)
    q = bar.q
    # where the centering did not converge the point can sit on the boundary (s, delta or r of
    # 0): the estimates are then inf or NaN, a certificate that does not verify, and the caller
    # tries the next tau
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = s * s - np.sum(u * u, axis=-1)
        sig_s = ((q - 2) / s + 2.0 * s / delta - bar.pull) / tau[:, None]
        sig_u = (-2.0 * u / delta[..., None]) / tau[:, None, None]
        # the pull shifts the estimate by pull / tau; project back into each (self-dual) cone
        sig_s = np.maximum(sig_s, np.linalg.norm(sig_u, axis=-1))
        s_x = np.einsum("bjm,bj->bm", C, sig_s) + np.einsum("bjam,bja->bm", D, sig_u)
        nu = 1.0 / (tau[:, None] * r[:, :nl])
    return s_x, nu


def central_path_certificate(opts, prob: ExistenceProblem, run: MarginRun, j: int, X0, N, A, b) -> Certificate:
    """A Farkas certificate from the central path of phase I.

    On the central path at parameter ``tau`` the barrier gradients are dual feasible
    (each in its self-dual cone) and ``y.F - nu.b = -t (1 - nu_cap) - nu_total / tau``, which
    is positive once ``tau > nu_total / |t*|``. A moderate ``tau`` centers accurately, so the
    certificate is taken there and checked; a larger ``tau`` is tried if it fails.
    """
    g = prob.grasp
    bar = take(run.bar, np.array([j]))  # type: ignore[attr-defined]
    nl = A.shape[1]
    c = np.zeros((1, bar.Sv.shape[2]))
    c[0, -1] = -1.0
    t = abs(float(run.t[j])) or 1e-12
    start = getattr(run, "start", None)
    best = None
    for factor in (1e2, 1e3, 1e4, 1e6):
        tau = factor * bar.degree / t
        v0 = run.v[j : j + 1].copy()
        if start is not None:  # see _toward_start
            v0 = _toward_start(v0, start[j : j + 1], bar.degree / tau)
        v, _, _ = newton_center(bar, v0, c, tau, 1.0, np.ones(1, bool), 1e-16, opts.max_iter, kernel=opts.kernel)
        s_x, nu = central_path_duals(bar, v, np.array([tau]), g.cones.C[None], g.cones.D[None], A[j : j + 1], nl)
        rhs = A[j].T @ nu[0] - s_x[0]
        y = wrench_multipliers(g, rhs)
        norm = np.linalg.norm(np.concatenate([y, nu[0]]))
        best = Certificate(y=y / norm, nu=nu[0] / norm)
        if best.verify(g, prob.wrench, prob.bounds, tol=CERTIFICATE_TOL):
            return best
    assert best is not None
    return interior_certificate(opts, prob, A[j], b[j]) or best


def _toward_start(v: np.ndarray, start: np.ndarray, gap: float) -> np.ndarray:
    """Where the centering at a smaller ``tau`` starts: phase I's end ``v`` (the path's last
    central point, its slacks near the boundary) moved toward phase I's strictly feasible
    ``start`` until its margin is ``gap`` (the central point's distance to the optimum,
    ``degree / tau``) below: inside by about as much as that central point, so a few Newton
    steps reach it instead of a hundred from the boundary."""
    drop = float(v[0, -1] - start[0, -1])  # the start's margin is below the end's
    theta = min(1.0, gap / drop) if drop > 0.0 else 0.0
    return v + theta * (start - v)


def block_certificate(
    opts, prob: ExistenceProblem, v: np.ndarray, row_contact: np.ndarray, b: np.ndarray, scale: float
) -> Certificate | None:
    """:func:`central_path_certificate` on the forces (``blocks.existence_center``): from the last
    central point ``v = (x, t)`` (scaled units; ``t < 0``) of a "no" by blocks per contact, the
    central points at larger ``tau`` and their barrier gradients as duals. None when none of them
    verifies (the caller then takes the general path, which also tries the dual problem)."""
    from . import blocks as _blocks

    g = prob.grasp
    A = prob.inequalities[0]
    cones = g.cones
    q = cones.q.astype(float)
    nl = A.shape[0]
    degree = float(q.sum() + nl + 1)
    t = abs(float(v[-1])) or 1e-12
    X0 = g.particular_force(prob.wrench) / scale
    friction = tuple((c.model, c.mu, c.mu_t) for c in g.contacts)
    Vt_r = g._svd[2][: g.rank]
    for factor in (1e2, 1e3, 1e4, 1e6):
        tau = factor * degree / t
        ok, w = _blocks.existence_center(friction, A, row_contact, b, 1.0 / scale, Vt_r, X0, v, tau, opts.max_iter)
        if not ok:
            continue
        x, tw = w[:-1], w[-1]
        s = cones.C @ x - tw
        u = np.einsum("jam,m->ja", cones.D, x)
        delta = s * s - np.sum(u * u, axis=-1)
        sig_s = ((q - 2) / s + 2.0 * s / delta - PULL) / tau
        sig_u = (-2.0 * u / delta[:, None]) / tau
        sig_s = np.maximum(sig_s, np.linalg.norm(sig_u, axis=-1))  # as central_path_duals
        s_x = cones.C.T @ sig_s + np.einsum("jam,ja->m", cones.D, sig_u)
        nu = 1.0 / (tau * (b - A @ x - tw))
        y = wrench_multipliers(g, A.T @ nu - s_x)
        norm = np.linalg.norm(np.concatenate([y, nu]))
        cert = Certificate(y=y / norm, nu=nu / norm)
        if cert.verify(g, prob.wrench, prob.bounds, tol=CERTIFICATE_TOL):
            return cert
    return None


def interior_certificate(opts, prob: ExistenceProblem, A: np.ndarray, b: np.ndarray) -> Certificate | None:
    """A certificate strictly inside the dual cones, found as a point of the dual problem.

    Near the boundary of feasibility the central-path estimates are not accurate enough;
    then solve, over ``w = (y, nu)`` with ``y`` in range(G), the bounded dual problem
    ``max y.F - nu.b`` s.t. ``A^T nu - G^T y`` in ``K*`` (its arrow pieces), ``nu >= 0`` and
    ``sum_i s_i3 + sum nu = 1``, by a phase I (an interior point) and path following.
    Every iterate is strictly dual feasible, so one with a positive gap is a valid
    certificate by construction, not an estimate. A and b in scaled units.
    """
    g = prob.grasp
    F = np.asarray(prob.wrench) / scale_of(g.particular_force(prob.wrench), prob.inequalities[1])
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

    def barrier(margin: bool) -> Barrier:
        Sv, Uv, Rv = CM @ Nw, np.einsum("jaw,wp->jap", DM, Nw), -(sel @ Nw)
        if margin:
            Sv = np.concatenate([Sv, -np.ones((Sv.shape[0], 1))], axis=1)
            Uv = np.concatenate([Uv, np.zeros(Uv.shape[:2] + (1,))], axis=2)
            Rv = np.concatenate([Rv, np.ones((nl, 1))], axis=1)
        return Barrier(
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
    run = maximize_margin(
        barrier(True), p, stop_when_positive=True, gap_tol=opts.gap_tol, kernel=opts.kernel, max_iter=opts.max_iter
    )
    if not run.t[0] > 0:
        return None
    bar = barrier(False)
    v = run.v[:, :p].copy()
    gap_w = np.concatenate([Ur.T @ F, -b])
    c = -(Nw.T @ gap_w)[None]  # minimize -gap
    tau, best = 1.0, None
    for _ in range(40):
        v, _, _ = newton_center(
            bar, v, c, tau, 1.0, np.ones(1, bool), opts.newton_tol, opts.max_iter, kernel=opts.kernel
        )
        w = w0 + Nw @ v[0]
        y, nu = Ur @ w[: Ur.shape[1]], w[Ur.shape[1] :]
        scale = float(np.linalg.norm(np.concatenate([y, nu])))
        certificate = Certificate(y=y / scale, nu=np.maximum(nu, 0.0) / scale)
        if gap_w @ w > 0 and certificate.verify(g, prob.wrench, prob.bounds, tol=CERTIFICATE_TOL):
            best = certificate
            if bar.degree / tau < 1e-3 * (gap_w @ w):  # well inside: stop
                break
        if bar.degree / tau <= opts.gap_tol:
            break
        tau *= 10.0
    return best


# ---------------------------------------------------------------- optimization


def capacity_certificate(prob, bar: Barrier, run: MarginRun, j: int, A: np.ndarray) -> Certificate | None:
    """A Farkas certificate that no ``s`` makes ``F0 + s d`` feasible, from the end of the
    capacity's phase I (``s`` is a free variable of it): the central-path duals give ``(y, nu)``;
    ``y`` is projected onto ``y.d = 0`` so that ``y.(F0 + s d) = y.F0`` for every ``s``, and the
    certificate is kept only if it verifies for ``F0`` (then it holds on the whole line).
    """
    g = prob.grasp
    nl = A.shape[1]
    sub = take(bar, np.array([j]))
    s_x, nu = central_path_duals(
        sub, run.v[j : j + 1], run.tau[j : j + 1], g.cones.C[None], g.cones.D[None], A[j : j + 1], nl
    )
    y = wrench_multipliers(g, A[j].T @ nu[0] - s_x[0])
    d = np.asarray(prob.direction, dtype=float)
    y = y - (y @ d) / (d @ d) * d
    norm = float(np.linalg.norm(np.concatenate([y, nu[0]])))
    if not np.isfinite(norm) or norm == 0.0:
        return None
    certificate = Certificate(y=y / norm, nu=nu[0] / norm)
    if certificate.verify(g, prob.base_wrench, prob.bounds, tol=CERTIFICATE_ACCEPT_TOL):
        return certificate
    return None
