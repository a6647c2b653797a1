"""The linearized baseline: each friction cone replaced by an inscribed pyramid; ProxSuite LPs.

This is the classical method that Han, Trinkle & Li argue against (their introduction): it is
conservative (the pyramid lies inside the cone, so it rejects wrenches the cone accepts) and
its answers depend on the tangent axes ``t1, t2`` of the contact frames (the pyramid is not
isotropic). handgrasp keeps it to show both faults with numbers.

The pyramids, in the contact frame of each contact (``k >= 3`` facets, tangent-plane angles
measured from ``t1``):

- ``pcwf``: the tangential force ``x_t = (x1, x2)`` lies in the regular ``k``-gon inscribed in
  the friction disk of radius ``mu x3``, with vertices at angles ``2 pi j / k``. Its facets are
  ``n_j . x_t <= mu x3 cos(pi/k)`` with normals ``n_j`` at angles ``2 pi j / k + pi / k``.
  Written with the polygon gauge ``|x_t|_k = max_j n_j . x_t / cos(pi/k)`` (``>= |x_t|``,
  equal at the vertices): ``|x_t|_k <= mu x3``.
- ``sfce`` and ``sfcl``: the inscribed *bicone* ``|x_t|_k / mu + |x4| / mu_t <= x3``, ``2k``
  facets ``n_j . x_t / (mu cos(pi/k)) +- x4 / mu_t <= x3``. It lies inside the linear soft
  finger cone (``|x_t| <= |x_t|_k``) and hence inside the elliptic one
  (``sqrt(a^2 + b^2) <= a + b`` for ``a, b >= 0``); it touches both, at the polygon vertices
  (``x4 = 0``) and at the pure-torsion points (``x_t = 0``, ``|x4| = mu_t x3``).

**Slacks in force units.** Each facet row ``a`` is scaled so that its slack ``a . x_i`` is the
pyramid counterpart of the smallest eigenvalue of ``P_i(x_i)`` (``cones.cone_margin``):
``mu x3 - |x_t|_k`` for pcwf (exact: ``mu x3 - |x_t|``), ``x3 - |x_t|_k / mu - |x4| / mu_t`` for
sfce (exact: ``x3 - |(x_t / mu, x4 / mu_t)|``), and for sfcl ``mu x3 - |x_t|_k - mu |x4| / mu_t``
together with the row ``x3`` (exact: ``min(x3, mu x3 - |x_t| - mu |x4| / mu_t)``). So for every
``x``, ``pyramid_margin <= cone_margin``: every pyramid margin below is a lower bound on the
exact margin of docs/concepts.md, and the force that attains it is a witness for the exact cones.

Every problem becomes an LP (or, for force optimization, a QP with a tiny regularization),
solved with ``proxsuite.proxqp.dense``. Each LP here is feasible and bounded by construction
(margins, phase I / phase II, a recession test for unbounded capacity), so ProxSuite's
infeasibility detection, which misfires on such LPs, is switched off.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from proxsuite import proxqp

from ..core.contacts import Contact
from ..core.exceptions import InvalidInputError, SolverError
from ..core.grasp import RANGE_RTOL as GRASP_RANGE_RTOL
from ..core.grasp import RANK_RTOL, Grasp
from ..core.problems import CapacityProblem, ExistenceProblem, ForceClosureProblem, OptimizationProblem
from ..core.results import (
    INACCURATE,
    INFEASIBLE,
    MAX_ITERATIONS,
    NUMERICAL_ERROR,
    OPTIMAL,
    UNBOUNDED,
    CapacityResult,
    Certificate,
    ExistenceResult,
    ForceClosureResult,
    OptimizationResult,
)

#: Relative size of the quadratic term that makes the linear-objective optimum unique:
#: ``H = REGULARIZATION / scale * I`` with ``scale = max(1, |F|_inf, |b|_inf)`` [1/N], so the
#: objective ``w^T x`` moves by about ``REGULARIZATION * |x|^2 / scale`` (~1e-9 relative).
REGULARIZATION = 1e-9

#: The verdict "F outside range" (of ``[G, -d]`` for a capacity): the grasp's one tolerance.
RANGE_RTOL = GRASP_RANGE_RTOL

#: ProxSuite's lower bound for one-sided rows.
_NO_LOWER = -1e20

#: Message of every optimization result: the MAXDET barrier has no linear form.
LINEAR_OBJECTIVE_MESSAGE = "linearized: linear objective over pyramids"

_STATUS = {
    "PROXQP_SOLVED": OPTIMAL,
    "PROXQP_MAX_ITER_REACHED": MAX_ITERATIONS,
    "PROXQP_PRIMAL_INFEASIBLE": INFEASIBLE,
    "PROXQP_DUAL_INFEASIBLE": UNBOUNDED,
    "PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE": INACCURATE,
    "PROXQP_NOT_RUN": NUMERICAL_ERROR,
}


def _check_facets(k: object) -> int:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or int(k) < 3:
        raise InvalidInputError("k", k, "the number of pyramid facets must be an integer >= 3")
    return int(k)


def polygon_normals(k: int) -> np.ndarray:
    """Facet normals of the inscribed ``k``-gon divided by ``cos(pi/k)``, shape ``(k, 2)``.

    Row ``j`` is ``(cos th_j, sin th_j) / cos(pi/k)``, ``th_j = 2 pi j / k + pi / k`` (angles
    from ``t1``), so that ``max_j row_j . v`` is the polygon gauge ``|v|_k``: 1 on the ``k``-gon
    whose vertices lie on the unit circle at angles ``2 pi j / k``.
    """
    k = _check_facets(k)
    theta = 2.0 * np.pi * np.arange(k) / k + np.pi / k
    return np.column_stack([np.cos(theta), np.sin(theta)]) / math.cos(math.pi / k)


def pyramid_facets(contact: Contact, k: int = 8) -> np.ndarray:
    """Facet rows ``a_j`` (n_facets, m_i): ``x_i`` is in the pyramid iff all ``a_j . x_i >= 0``.

    pcwf: ``k`` rows ``(-N_j, mu)``; sfce: ``2k`` rows ``(-N_j / mu, 1, -+1 / mu_t)``; sfcl:
    ``2k`` rows ``(-N_j, mu, -+mu / mu_t)`` and the row ``(0, 0, 1, 0)``. ``N_j`` are the rows of
    :func:`polygon_normals`. The scaling makes each slack a lower bound on the smallest
    eigenvalue of ``P_i(x_i)`` (module docstring).
    """
    N = polygon_normals(k)
    k = N.shape[0]
    mu = contact.mu
    if contact.model == "pcwf":
        return np.column_stack([-N, np.full(k, mu)])
    mu_t = contact.mu_t
    assert mu_t is not None
    # the bicone in sfcl scaling: mu x3 - n.x_t/cos -+ mu x4/mu_t >= 0
    upper = np.column_stack([-N, np.full(k, mu), np.full(k, -mu / mu_t)])
    lower = np.column_stack([-N, np.full(k, mu), np.full(k, mu / mu_t)])
    bicone = np.vstack([upper, lower])
    if contact.model == "sfce":
        return bicone / mu
    return np.vstack([bicone, [0.0, 0.0, 1.0, 0.0]])


def pyramid_margin(contact: Contact, x_i: np.ndarray, k: int = 8) -> float:
    """Smallest facet slack of ``x_i`` [N]: ``>= 0`` iff in the pyramid; ``<= cone_margin``."""
    return float(np.min(pyramid_facets(contact, k) @ np.asarray(x_i, dtype=float)))


def stack_pyramid_facets(grasp: Grasp, k: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """All facet rows of a grasp: ``W (n_rows, m)`` with slacks ``W x``, and each row's contact."""
    blocks, owner = [], []
    o = grasp.offsets
    for i, contact in enumerate(grasp.contacts):
        rows = pyramid_facets(contact, k)
        block = np.zeros((rows.shape[0], grasp.m))
        block[:, o[i] : o[i + 1]] = rows
        blocks.append(block)
        owner.extend([i] * rows.shape[0])
    return np.vstack(blocks), np.array(owner)


@dataclass(frozen=True)
class _Equalities:
    """``M v = rhs`` as full-rank rows ``Q v = q`` with ``Q = B^T D M``, ``q = B^T D rhs``.

    B: orthonormal basis of range(D M); residual: ``D rhs - B B^T D rhs``, the (row-weighted)
    part of ``rhs`` outside range(M); ``rhs`` is in range(M) iff it is zero.
    """

    Q: np.ndarray
    q: np.ndarray
    B: np.ndarray
    D: np.ndarray
    residual: np.ndarray

    def outside(self, rhs: np.ndarray) -> bool:
        size = float(np.linalg.norm(self.D * rhs))
        return float(np.linalg.norm(self.residual)) > RANGE_RTOL * max(size, 1e-300)

    def range_certificate(self, n_bounds: int) -> Certificate:
        """``y = D r / |D r|``: ``G^T y = 0`` and ``y.F = |r|^2 / |D r| > 0``."""
        y = self.D * self.residual
        return Certificate(y=y / np.linalg.norm(y), nu=np.zeros(n_bounds))


def _equalities(M: np.ndarray, rhs: np.ndarray, D: np.ndarray) -> _Equalities:
    DM = D[:, None] * M
    U, s, _ = np.linalg.svd(DM, full_matrices=False)
    r = int(np.sum(s > RANK_RTOL * s[0])) if s.size and s[0] > 0 else 0
    B = U[:, :r]
    Drhs = D * rhs
    return _Equalities(B.T @ DM, B.T @ Drhs, B, D, Drhs - B @ (B.T @ Drhs))


@dataclass
class _QPOutput:
    x: np.ndarray
    y: np.ndarray  # multipliers of the equality rows (ProxSuite: + y.(A x - b))
    z: np.ndarray  # multipliers of the inequality rows (>= 0 where C x <= u is active)
    status: str
    iterations: int
    seconds: float


class LinearizedSolver:
    """Friction pyramids with ``k`` facets in place of the cones; LPs and QPs on ProxSuite.

    k: number of facets of each friction polygon (``>= 3``; soft fingers get ``2k`` facets)
    eps_abs: ProxSuite's absolute tolerance (``eps_rel`` is 0)
    max_iter: ProxSuite's iteration limit per LP or QP
    margin_tol: a wrench is feasible iff ``t* >= -margin_tol * max(1, |F|_inf)``; force closure
        iff ``rank G = 6`` and ``t* > margin_tol``

    The answers are those of the pyramids, not of the exact cones: conservative, and dependent
    on the tangent axes. ``iterations`` and ``solve_time`` [s] add up every ProxSuite solve.
    """

    name = "linearized"

    def __init__(self, k: int = 8, eps_abs: float = 1e-9, max_iter: int = 10000, margin_tol: float = 1e-7) -> None:
        self.k = _check_facets(k)
        if not (isinstance(eps_abs, (int, float)) and math.isfinite(eps_abs) and eps_abs > 0):
            raise InvalidInputError("eps_abs", eps_abs, "must be a finite number > 0")
        if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
            raise InvalidInputError("max_iter", max_iter, "must be an integer >= 1")
        if not (isinstance(margin_tol, (int, float)) and math.isfinite(margin_tol) and margin_tol >= 0):
            raise InvalidInputError("margin_tol", margin_tol, "must be a finite number >= 0")
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)
        self.margin_tol = float(margin_tol)

    def __repr__(self) -> str:
        return f"LinearizedSolver(k={self.k}, eps_abs={self.eps_abs!r}, max_iter={self.max_iter})"

    # -- ProxSuite ---------------------------------------------------------------------------

    def _solve(
        self,
        g: np.ndarray,
        A: np.ndarray,
        b: np.ndarray,
        C: np.ndarray,
        u: np.ndarray,
        H: np.ndarray | None = None,
    ) -> _QPOutput:
        """``min 1/2 v^T H v + g^T v`` s.t. ``A v = b``, ``C v <= u`` (``H = 0``: an LP)."""
        n, n_eq, n_in = g.size, A.shape[0], C.shape[0]
        H = np.zeros((n, n)) if H is None else H
        started = time.perf_counter()
        try:
            qp = proxqp.dense.QP(n, n_eq, n_in)
            settings = qp.settings
            settings.eps_abs = self.eps_abs
            settings.eps_rel = 0.0
            settings.max_iter = self.max_iter
            settings.verbose = False
            # Every LP and QP built here is feasible and bounded; ProxSuite 0.8's infeasibility
            # test reports PRIMAL_INFEASIBLE on such LPs (H = 0) within a few iterations.
            settings.eps_primal_inf = 1e-14
            settings.eps_dual_inf = 1e-14
            qp.init(
                H,
                g,
                A if n_eq else None,
                b if n_eq else None,
                C if n_in else None,
                np.full(n_in, _NO_LOWER) if n_in else None,
                u if n_in else None,
            )
            qp.solve()
        except Exception as err:  # ProxSuite raises plain RuntimeError / ValueError
            raise SolverError(f"linearized: ProxSuite failed: {err}") from err
        res = qp.results
        status = _STATUS.get(str(res.info.status).rsplit(".", 1)[-1], NUMERICAL_ERROR)
        x = np.array(res.x, dtype=float)
        if not np.all(np.isfinite(x)):
            status = NUMERICAL_ERROR
        return _QPOutput(
            x,
            np.array(res.y, dtype=float),
            np.array(res.z, dtype=float),
            status,
            int(res.info.iter),
            time.perf_counter() - started,
        )

    # -- the margin LP shared by existence, optimization (phase I) and capacity (phase I) ------

    def _margin_lp(self, M: np.ndarray, rhs: np.ndarray, W: np.ndarray, A: np.ndarray, b: np.ndarray) -> _QPOutput:
        """``max t`` s.t. ``M v = rhs``, ``W x >= t``, ``A x + t <= b``, ``t <= 1`` (v = x, ..).

        ``M`` has rows in full rank (``_equalities``); ``x`` is the first ``m`` entries of ``v``.
        Variables ``(v, t)``; the inequality rows (and duals ``z``) are in the order facets,
        bounds, ``t <= 1``. Always feasible and bounded when ``rhs`` is in range(M).
        """
        n_v = M.shape[1]
        m = W.shape[1]
        n_w, n_b = W.shape[0], A.shape[0]
        C = np.zeros((n_w + n_b + 1, n_v + 1))
        C[:n_w, :m] = -W
        C[: n_w + n_b, -1] = 1.0
        if n_b:
            C[n_w : n_w + n_b, :m] = A
        C[-1, -1] = 1.0
        u = np.concatenate([np.zeros(n_w), b, [1.0]])
        Aeq = np.hstack([M, np.zeros((M.shape[0], 1))])
        g = np.zeros(n_v + 1)
        g[-1] = -1.0
        return self._solve(g, Aeq, rhs, C, u)

    @staticmethod
    def _realized_margin(x: np.ndarray, W: np.ndarray, A: np.ndarray, b: np.ndarray) -> float:
        """``min(W x, b - A x, 1)``: the margin that the force ``x`` itself attains."""
        slack = [1.0, float(np.min(W @ x))]
        if A.shape[0]:
            slack.append(float(np.min(b - A @ x)))
        return min(slack)

    # -- the four problems -------------------------------------------------------------------

    def force_closure(self, problem: ForceClosureProblem) -> ForceClosureResult:
        """``t* = max t`` s.t. ``G x = 0``, every facet slack ``>= t``, sum of normal components 1.

        Force closure of the pyramids iff ``rank G = 6`` and ``t* > margin_tol``. The pyramid
        ``t*`` is a lower bound on the exact margin (the pyramids are inscribed).
        """
        grasp = problem.grasp
        W, _ = stack_pyramid_facets(grasp, self.k)
        Gr = _equalities(grasp.G, np.zeros(6), grasp.row_weights).Q
        e = np.zeros(grasp.m)
        e[grasp.normal_index] = 1.0
        M = np.vstack([Gr, e])
        rhs = np.concatenate([np.zeros(Gr.shape[0]), [1.0]])
        n_w, m = W.shape
        C = np.hstack([-W, np.ones((n_w, 1))])
        g = np.zeros(m + 1)
        g[-1] = -1.0
        out = self._solve(g, np.hstack([M, np.zeros((M.shape[0], 1))]), rhs, C, np.zeros(n_w))
        rank = grasp.rank
        if out.status != OPTIMAL:
            return ForceClosureResult(
                status=out.status,
                solver=self.name,
                iterations=out.iterations,
                solve_time=out.seconds,
                problem=problem,
                has_force_closure=False,
                rank=rank,
                margin=np.nan,
                internal_force=None,
                message=f"linearized: the margin LP ended with status {out.status}",
            )
        x = out.x[:m]
        margin = float(np.min(W @ x))
        closure = rank == 6 and margin > self.margin_tol
        message = "" if rank == 6 else f"rank G = {rank} < 6: no force closure whatever the margin"
        return ForceClosureResult(
            status=OPTIMAL,
            solver=self.name,
            iterations=out.iterations,
            solve_time=out.seconds,
            problem=problem,
            has_force_closure=closure,
            rank=rank,
            margin=margin,
            internal_force=x,
            message=message,
        )

    def existence(self, problem: ExistenceProblem) -> ExistenceResult:
        """``t* = max t`` s.t. ``G x = F``, facet slacks ``>= t``, ``A x + t <= b``, ``t <= 1``.

        Feasible (for the pyramids) iff ``t* >= -margin_tol * max(1, |F|_inf)``; the returned force
        then also satisfies the exact cones. A "no" carries the LP dual as a certificate only when
        it verifies against the exact cones (``Certificate.verify``): the pyramid's dual cone is
        larger than ``K*``, so for a wrench that only the pyramid rejects no exact certificate can
        exist, and the message says so.
        """
        started = time.perf_counter()
        grasp, F = problem.grasp, problem.wrench
        A, b, _ = problem.inequalities
        eq = _equalities(grasp.G, F, grasp.row_weights)
        if not grasp.in_range(F):  # the one verdict of every backend (Grasp.in_range)
            cert: Certificate | None = eq.range_certificate(A.shape[0])
            message = (
                f"the wrench is not in range(G) (rank {grasp.rank}); residual {float(np.linalg.norm(eq.residual)):.3g}"
            )
            if not cert.verify(grasp, F, problem.bounds):  # type: ignore[union-attr]
                cert, message = None, message + "; the range certificate did not verify"
            return ExistenceResult(
                status=INFEASIBLE,
                solver=self.name,
                iterations=0,
                solve_time=time.perf_counter() - started,
                problem=problem,
                feasible=False,
                margin=-np.inf,
                force=None,
                certificate=cert,
                message=message,
            )
        W, _ = stack_pyramid_facets(grasp, self.k)
        out = self._margin_lp(eq.Q, eq.q, W, A, b)
        if out.status != OPTIMAL:
            return ExistenceResult(
                status=out.status,
                solver=self.name,
                iterations=out.iterations,
                solve_time=out.seconds,
                problem=problem,
                feasible=False,
                margin=np.nan,
                force=None,
                certificate=None,
                message=f"linearized: the margin LP ended with status {out.status}",
            )
        m = grasp.m
        x = out.x[:m]
        margin = self._realized_margin(x, W, A, b)
        scale = max(1.0, float(np.max(np.abs(F))))
        if margin >= -self.margin_tol * scale:
            return ExistenceResult(
                status=OPTIMAL,
                solver=self.name,
                iterations=out.iterations,
                solve_time=out.seconds,
                problem=problem,
                feasible=True,
                margin=margin,
                force=x,
            )
        cert, why = self._certificate(out, problem, eq, W.shape[0])
        return ExistenceResult(
            status=INFEASIBLE,
            solver=self.name,
            iterations=out.iterations,
            solve_time=out.seconds,
            problem=problem,
            feasible=False,
            margin=margin,
            force=None,
            certificate=cert,
            message=why,
        )

    def _certificate(
        self, out: _QPOutput, problem: ExistenceProblem, eq: _Equalities, n_w: int
    ) -> tuple[Certificate | None, str]:
        """``(y, nu)`` from the LP duals, kept only if it verifies against the exact cones.

        ProxSuite's Lagrangian is ``-t + y.(B^T D (G x - F)) + z.(C (x, t) - u)``; stationarity
        gives ``G^T (D B y) - W^T z_W + A^T z_b = 0``. With ``Y = -D B y``, ``nu = z_b``:
        ``s = A^T nu - G^T Y = W^T z_W`` lies in the *pyramid's* dual cone, and the gap
        ``Y.F - nu.b = -t* + z_t > 0``.
        """
        grasp, F = problem.grasp, problem.wrench
        A, b, _ = problem.inequalities
        n_b = A.shape[0]
        y = -eq.D * (eq.B @ out.y)
        nu = np.maximum(out.z[n_w : n_w + n_b], 0.0)
        norm = float(np.sqrt(y @ y + nu @ nu))
        if not np.isfinite(norm) or norm == 0.0:
            return (
                None,
                "linearized: the pyramids reject the wrench; the LP duals are zero or not finite",
            )
        cert = Certificate(y=y / norm, nu=nu / norm)
        if cert.verify(grasp, F, problem.bounds):
            return cert, ""
        e = cert.evidence(grasp, F, problem.bounds)
        return None, (
            "linearized: the pyramids reject the wrench, but their LP dual does not verify against "
            f"the exact dual cones (gap {e['gap']:.3g}, min exact dual-cone margin "
            f"{min(e['dual_cone_margins']):.3g}): the pyramid's dual cone is larger than K*, "
            "so the "
            "exact cones may accept this wrench (no certificate)"
        )

    def optimization(self, problem: OptimizationProblem) -> OptimizationResult:
        """``min w^T x`` s.t. ``G x = F``, ``x`` in the pyramids, ``A x <= b`` (either objective).

        The MAXDET barrier ``-ln det P(x)`` has no linear counterpart, so ``objective="maxdet"``
        is solved like ``"linear"``. A quadratic term ``REGULARIZATION / scale * |x|^2 / 2``
        makes the optimum unique (the linear optimum is often a whole face); the reported
        objective is ``w^T x``. Phase I is the existence margin LP; phase II runs with the
        constraints relaxed by ``max(0, -t*)`` (at most ``margin_tol * scale``) so that it is
        always feasible.
        """
        grasp, F = problem.grasp, problem.wrench
        A, b, _ = problem.inequalities
        w = problem.weight_vector
        eq = _equalities(grasp.G, F, grasp.row_weights)
        if not grasp.in_range(F):  # the one verdict of every backend (Grasp.in_range)
            return OptimizationResult(
                status=INFEASIBLE,
                solver=self.name,
                iterations=0,
                solve_time=0.0,
                problem=problem,
                objective=np.inf,
                force=None,
                history=None,
                message=f"{LINEAR_OBJECTIVE_MESSAGE}; the wrench is not in range(G) "
                f"(residual {float(np.linalg.norm(eq.residual)):.3g})",
            )
        W, _ = stack_pyramid_facets(grasp, self.k)
        Gr, Fr = eq.Q, eq.q
        phase1 = self._margin_lp(Gr, Fr, W, A, b)
        m = grasp.m
        iterations, seconds = phase1.iterations, phase1.seconds
        if phase1.status != OPTIMAL:
            return OptimizationResult(
                status=phase1.status,
                solver=self.name,
                iterations=iterations,
                solve_time=seconds,
                problem=problem,
                objective=np.nan,
                force=None,
                history=None,
                message=f"{LINEAR_OBJECTIVE_MESSAGE}; phase I ended with status {phase1.status}",
            )
        t1 = self._realized_margin(phase1.x[:m], W, A, b)
        scale = max(1.0, float(np.max(np.abs(F))))
        if t1 < -self.margin_tol * scale:
            return OptimizationResult(
                status=INFEASIBLE,
                solver=self.name,
                iterations=iterations,
                solve_time=seconds,
                problem=problem,
                objective=np.inf,
                force=None,
                history=None,
                message=f"{LINEAR_OBJECTIVE_MESSAGE}; the pyramids reject the wrench (margin {t1:.3g})",
            )
        relax = max(0.0, -t1)
        bound_scale = float(np.max(np.abs(b))) if b.size else 0.0
        H = (REGULARIZATION / max(scale, bound_scale)) * np.eye(m)
        C = np.vstack([-W, A])
        u = np.concatenate([np.full(W.shape[0], relax), b + relax])
        out = self._solve(w.astype(float), Gr, Fr, C, u, H)
        iterations += out.iterations
        seconds += out.seconds
        if out.status != OPTIMAL:
            return OptimizationResult(
                status=out.status,
                solver=self.name,
                iterations=iterations,
                solve_time=seconds,
                problem=problem,
                objective=np.inf if out.status == INFEASIBLE else np.nan,
                force=None,
                history=None,
                message=f"{LINEAR_OBJECTIVE_MESSAGE}; the QP ended with status {out.status}",
            )
        x = out.x
        return OptimizationResult(
            status=OPTIMAL,
            solver=self.name,
            iterations=iterations,
            solve_time=seconds,
            problem=problem,
            objective=float(w @ x),
            force=x,
            history=None,
            message=LINEAR_OBJECTIVE_MESSAGE,
        )

    def capacity(self, problem: CapacityProblem) -> CapacityResult:
        """``s* = max s`` s.t. ``G x = F0 + s d``, ``x`` in the pyramids, ``A x <= b``.

        Three LPs: phase I (the margin LP in ``(x, s)``: is any ``s`` feasible?), a recession
        test (``max s`` s.t. ``G x = s d``, pyramids, ``A x <= 0``, ``s <= 1``: its optimum is 1
        exactly when ``s`` is unbounded, capacity ``inf``, status ``unbounded``), and phase II.
        No feasible ``s``: status ``infeasible``, capacity ``-inf``.
        """
        grasp = problem.grasp
        F0, d = problem.base_wrench, problem.direction
        A, b, _ = problem.inequalities
        m = grasp.m
        M = np.hstack([grasp.G, -d[:, None]])  # M (x, s) = F0
        eq = _equalities(M, F0, grasp.row_weights)
        if eq.outside(F0):
            return CapacityResult(
                status=INFEASIBLE,
                solver=self.name,
                iterations=0,
                solve_time=0.0,
                problem=problem,
                capacity=-np.inf,
                force=None,
                message=f"no s puts F0 + s d in range(G) (residual {float(np.linalg.norm(eq.residual)):.3g})",
            )
        Mr, F0r = eq.Q, eq.q
        W, _ = stack_pyramid_facets(grasp, self.k)
        n_w, n_b = W.shape[0], A.shape[0]
        phase1 = self._margin_lp(Mr, F0r, W, A, b)
        iterations, seconds = phase1.iterations, phase1.seconds
        if phase1.status != OPTIMAL:
            return CapacityResult(
                status=phase1.status,
                solver=self.name,
                iterations=iterations,
                solve_time=seconds,
                problem=problem,
                capacity=np.nan,
                force=None,
                message=f"linearized: phase I ended with status {phase1.status}",
            )
        t1 = self._realized_margin(phase1.x[:m], W, A, b)
        scale = max(1.0, float(np.max(np.abs(F0))))
        if t1 < -self.margin_tol * scale:
            return CapacityResult(
                status=INFEASIBLE,
                solver=self.name,
                iterations=iterations,
                solve_time=seconds,
                problem=problem,
                capacity=-np.inf,
                force=None,
                message=f"linearized: no s is feasible for the pyramids (phase I margin {t1:.3g})",
            )
        # Inequality rows on v = (x, s): -W x <= ., A x <= ., and (recession only) s <= 1.
        C = np.zeros((n_w + n_b + 1, m + 1))
        C[:n_w, :m] = -W
        if n_b:
            C[n_w : n_w + n_b, :m] = A
        C[-1, -1] = 1.0
        g = np.zeros(m + 1)
        g[-1] = -1.0
        recession = self._solve(g, Mr, np.zeros(Mr.shape[0]), C, np.concatenate([np.zeros(n_w + n_b), [1.0]]))
        iterations += recession.iterations
        seconds += recession.seconds
        if recession.status != OPTIMAL:
            return CapacityResult(
                status=recession.status,
                solver=self.name,
                iterations=iterations,
                solve_time=seconds,
                problem=problem,
                capacity=np.nan,
                force=None,
                message=f"linearized: the recession test ended with status {recession.status}",
            )
        if recession.x[-1] > 0.5:
            return CapacityResult(
                status=UNBOUNDED,
                solver=self.name,
                iterations=iterations,
                solve_time=seconds,
                problem=problem,
                capacity=np.inf,
                force=None,
                message="linearized: the pyramids admit F0 + s d for every s >= the feasible ones",
            )
        relax = max(0.0, -t1)
        u = np.concatenate([np.full(n_w, relax), b + relax])
        out = self._solve(g, Mr, F0r, C[:-1], u)
        iterations += out.iterations
        seconds += out.seconds
        if out.status != OPTIMAL:
            return CapacityResult(
                status=out.status,
                solver=self.name,
                iterations=iterations,
                solve_time=seconds,
                problem=problem,
                capacity=np.nan,
                force=None,
                message=f"linearized: phase II ended with status {out.status}",
            )
        return CapacityResult(
            status=OPTIMAL,
            solver=self.name,
            iterations=iterations,
            solve_time=seconds,
            problem=problem,
            capacity=float(out.x[-1]),
            force=out.x[:m],
        )
