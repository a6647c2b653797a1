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


MAXDET itself goes first to the primal-dual method of ``maxdet.py`` (contact space, no
phase I, warm starts; ``MaxdetSolver`` and ``MaxdetBatchSolver`` of ``parametrized.py`` keep its
arrays for repeated solves); what it does not settle comes back here. With ``kernel="numba"``
(the default when numba is installed) both methods run compiled (``kernels.py``,
``barrier_kernels.py``) with the same iterates as the NumPy code.

The package: ``constants.py`` (every tolerance), ``barrier.py`` (the barrier and Newton
centering), ``margins.py`` (phase I), ``certificates.py`` (Farkas certificates), ``maxdet.py``
(primal-dual MAXDET), ``parametrized.py`` (reusable MAXDET models), this module (dispatch).
The native backend never calls another backend: where it cannot answer it says so in the
status (``no_interior``, ``unverified``, ``max_iterations``); ``handgrasp.solvers.fallback``
decides what to do about it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ...core.cones import arrow_margin
from ...core.exceptions import InvalidInputError
from ...core.problems import CapacityProblem, ExistenceProblem, ForceClosureProblem, OptimizationProblem
from ...core.results import (
    INFEASIBLE,
    MAX_ITERATIONS,
    NO_INTERIOR,
    NUMERICAL_ERROR,
    OPTIMAL,
    UNBOUNDED,
    UNVERIFIED,
    CapacityResult,
    Certificate,
    ExistenceResult,
    ForceClosureResult,
    OptimizationResult,
)
from . import certificates
from . import maxdet as _maxdet
from . import single as _single
from . import stacked as _stacked
from .barrier import Barrier, build_barrier, newton_center, without_margin
from .blocks import uses_blocks
from .constants import CERTIFICATE_ACCEPT_TOL, GAP_TOL, NEWTON_TOL, PULL, UNBOUNDED_LIMIT
from .margins import (
    MarginRun,
    _existence_parts,
    closure_basis,
    closure_dim,
    closure_one,
    existence_phase1,
    initial_margin_point,
    maximize_margin,
    prime_closure_bases,
    prime_svds,
)
from .maxdet import scale_of
from .memo import on_grasp

if TYPE_CHECKING:
    from .parametrized import MaxdetSolver

#: MAXDET methods of NativeSolver.
MAXDET_METHODS = ("primal-dual", "barrier")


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

    def closure_verdict(self, rank: int, margin: float) -> tuple[bool, str]:
        """Force closure from ``rank(G)`` and the margin ``t*``, and the result's message: closure
        needs rank 6 and a margin clear of the solver's accuracy."""
        message = "" if rank == 6 else f"rank(G) = {rank} < 6: some wrenches cannot be resisted"
        return rank == 6 and margin > self.gap_tol * 10, message

    # ---------------------------------------------------------------- single problems
    # a single problem is a group of one: the group methods directly, without the grouping
    def force_closure(self, problem: ForceClosureProblem) -> ForceClosureResult:
        return self._force_closure_group([problem])[0]

    def existence(self, problem: ExistenceProblem) -> ExistenceResult:
        return self._existence_group([problem])[0]

    def optimization(self, problem: OptimizationProblem, warm_start: np.ndarray | None = None) -> OptimizationResult:
        """MAXDET (or the linear objective); ``warm_start``: a previous force ``x`` to start from
        (used when strictly inside the cones, e.g. the last answer of a control loop)."""
        warm = None if warm_start is None else [warm_start]
        return self._optimization_group([problem], True, warm)[0]

    def capacity(self, problem: CapacityProblem) -> CapacityResult:
        return self._capacity_group([problem])[0]

    def parametrized_maxdet(self, problem: OptimizationProblem, warm_start: bool = True) -> MaxdetSolver:
        """A reusable MAXDET model for ``problem``'s grasp, rows and weights (``MaxdetSolver``)."""
        from .parametrized import MaxdetSolver

        return MaxdetSolver(problem, kernel=self.kernel, warm_start=warm_start, solver=self)

    # ---------------------------------------------------------------- batches
    def force_closure_batch(self, problems: Sequence[ForceClosureProblem]) -> list[ForceClosureResult]:
        """Force closure of many grasps; grasps of one shape are solved together."""
        if self._stacks(problems):
            return _stacked.force_closure_batch(self, problems, self._force_closure_general)
        return self._force_closure_general(problems)

    def _force_closure_general(self, problems: Sequence[ForceClosureProblem]) -> list[ForceClosureResult]:
        prime_closure_bases([p.grasp for p in problems])
        return grouped(problems, self._force_closure_group, lambda p: (p.grasp.models, closure_dim(p.grasp)))

    def existence_batch(self, problems: Sequence[ExistenceProblem]) -> list[ExistenceResult]:
        if self._stacks(problems):
            return _stacked.existence_batch(self, problems, self._existence_general)
        return self._existence_general(problems)

    def _existence_general(self, problems: Sequence[ExistenceProblem]) -> list[ExistenceResult]:
        prime_svds([p.grasp for p in problems])
        return grouped(
            problems, self._existence_group, lambda p: (p.grasp.models, p.grasp.rank, len(p.inequalities[1]))
        )

    def _stacks(self, problems: Sequence) -> bool:
        """Whether a batch takes the stacked path of ``stacked.py`` (compiled kernels, the
        primal-dual method, enough problems)."""
        from . import margins

        return self.kernel == "numba" and margins.PRIMAL_DUAL and len(problems) >= _stacked.STACKED_MIN

    def optimization_batch(
        self,
        problems: Sequence[OptimizationProblem],
        record_history: bool = False,
        warm_start: Sequence[np.ndarray | None] | np.ndarray | None = None,
    ) -> list[OptimizationResult]:
        """Force optimization of many grasps; ``warm_start``: one previous force (or None) per
        problem."""
        if warm_start is None:
            if not record_history and self.maxdet == "primal-dual" and self._stacks(problems):
                return _stacked.optimization_batch(self, problems, lambda rest: self._optimization_general(rest, False))
            return self._optimization_general(problems, record_history)
        prime_svds([p.grasp for p in problems])
        if len(warm_start) != len(problems):
            raise InvalidInputError("warm_start", len(warm_start), f"needs one entry per problem ({len(problems)})")
        pairs = list(zip(problems, warm_start))
        return grouped(
            pairs,
            lambda group: self._optimization_group([g[0] for g in group], record_history, [g[1] for g in group]),
            lambda pair: (pair[0].grasp.models, pair[0].grasp.rank, len(pair[0].inequalities[1]), pair[0].objective),
        )

    def _optimization_general(
        self, problems: Sequence[OptimizationProblem], record_history: bool
    ) -> list[OptimizationResult]:
        prime_svds([p.grasp for p in problems])
        return grouped(
            problems,
            lambda group: self._optimization_group(group, record_history),
            lambda p: (p.grasp.models, p.grasp.rank, len(p.inequalities[1]), p.objective),
        )

    def capacity_batch(self, problems: Sequence[CapacityProblem]) -> list[CapacityResult]:
        if self._stacks(problems):
            # what the stacked path leaves has had the single question's arithmetic already
            return _stacked.capacity_batch(self, problems, lambda rest: self._capacity_general(rest, quick=False))
        return self._capacity_general(problems)

    def _capacity_general(self, problems: Sequence[CapacityProblem], quick: bool = True) -> list[CapacityResult]:
        prime_svds([p.grasp for p in problems])
        return grouped(
            problems,
            lambda group: self._capacity_group(group, quick),
            lambda p: (p.grasp.models, p.grasp.rank, len(p.inequalities[1])),
        )

    # ---------------------------------------------------------------- force closure
    def _force_closure_group(self, problems: Sequence[ForceClosureProblem]) -> list[ForceClosureResult]:
        start = time.perf_counter()
        grasps = [p.grasp for p in problems]
        B = len(problems)
        if B == 1:
            if self.kernel == "numba" and uses_blocks(grasps[0].m):
                quick = _single.force_closure_blocks(self, problems[0], start)
                if quick is not None:
                    return [quick]
            if self.kernel == "numba":
                quick = _single.force_closure_one(self, problems[0], start)
                if quick is not None:
                    return [quick]
            X0a, Na, feasible_norm, bar, v0 = closure_setup(grasps[0])
        else:
            X0a, Na, feasible_norm, bar, v0 = _closure_arrays(grasps)
        p = Na.shape[2]
        run = maximize_margin(bar, p, gap_tol=self.gap_tol, kernel=self.kernel, max_iter=self.max_iter, start=v0)
        elapsed = (time.perf_counter() - start) / B
        out = []
        for i, (prob, g) in enumerate(zip(problems, grasps)):
            x = X0a[i] + Na[i] @ run.v[i, :p]
            margin = float(run.t[i])
            if not feasible_norm[i]:
                out.append(
                    ForceClosureResult(
                        status=INFEASIBLE,
                        solver=self.name,
                        iterations=int(run.iterations[i]),
                        solve_time=elapsed,
                        problem=prob,
                        has_force_closure=False,
                        rank=g.rank,
                        margin=-np.inf,
                        internal_force=None,
                        message="no internal force has a positive sum of normal components",
                    )
                )
                continue
            status = OPTIMAL if run.converged[i] else MAX_ITERATIONS
            closure, message = self.closure_verdict(g.rank, margin)
            out.append(
                ForceClosureResult(
                    status=status,
                    solver=self.name,
                    iterations=int(run.iterations[i]),
                    solve_time=elapsed,
                    problem=prob,
                    has_force_closure=closure,
                    rank=g.rank,
                    margin=margin,
                    internal_force=x,
                    message=message,
                )
            )
        return out

    # ---------------------------------------------------------------- existence
    def _existence_group(self, problems: Sequence[ExistenceProblem]) -> list[ExistenceResult]:
        start = time.perf_counter()
        if self.kernel == "numba" and (len(problems) == 1 or uses_blocks(problems[0].grasp.m)):
            # one problem, or many contacts (whose "no" the blocks prove): each as a single
            # question first, so a batch answers what a problem alone gets
            quick = [_single.existence_one(self, p, start) for p in problems]
            rest = [p for p, q in zip(problems, quick) if q is None]
            if not rest:
                return quick  # type: ignore[return-value]
            answered = iter(self._existence_path(rest, start))
            return [q if q is not None else next(answered) for q in quick]
        return self._existence_path(problems, start)

    def _existence_path(self, problems: Sequence[ExistenceProblem], start: float) -> list[ExistenceResult]:
        """Existence by the path-following method (phase I, a certificate for every "no")."""
        B = len(problems)
        results: list[ExistenceResult | None] = [None] * B
        solvable = []
        for i, prob in enumerate(problems):
            if not prob.grasp.in_range(prob.wrench):
                y = prob.grasp.separating_wrench(prob.wrench)
                nl = len(prob.inequalities[1])
                results[i] = ExistenceResult(
                    status=INFEASIBLE,
                    solver=self.name,
                    iterations=0,
                    solve_time=0.0,
                    problem=prob,
                    feasible=False,
                    margin=-np.inf,
                    force=None,
                    certificate=Certificate(y=y, nu=np.zeros(nl)),
                    message="the wrench is not in the range of G",
                )
            else:
                solvable.append(i)
        if solvable:
            sub = [problems[i] for i in solvable]
            run, scales, X0, N, A, b = existence_phase1(self, sub)
            elapsed = (time.perf_counter() - start) / B
            p = N.shape[2]
            for j, i in enumerate(solvable):
                prob = sub[j]
                x = scales[j] * (X0[j] + N[j] @ run.v[j, :p])
                t = float(run.t[j] * scales[j])
                if not t >= -self.gap_tol * 10 * scales[j]:
                    results[i] = self._existence_no(prob, run, j, X0, N, A, b, t, elapsed)
                    continue
                results[i] = ExistenceResult(
                    status=OPTIMAL if run.converged[j] else MAX_ITERATIONS,
                    solver=self.name,
                    iterations=int(run.iterations[j]),
                    solve_time=elapsed,
                    problem=prob,
                    feasible=True,
                    margin=min(t, 1.0),
                    force=x,
                    certificate=None,
                    message="",
                )
        return [r for r in results if r is not None]

    def _existence_no(self, prob: ExistenceProblem, run, j: int, X0, N, A, b, t: float, elapsed: float):
        """The :class:`ExistenceResult` of a "no" (margin ``t < 0`` [N], problem ``j`` of the
        phase I ``run`` on the scaled arrays ``X0, N, A, b``): ``infeasible`` only with a
        certificate that verifies, else ``unverified``; ``elapsed``: the time before it [s]."""
        start = time.perf_counter()
        certificate = certificates.central_path_certificate(self, prob, run, j, X0, N, A, b)
        # a "no" only with a proof: a certificate that verifies
        verified = certificate.verify(prob.grasp, prob.wrench, prob.bounds, tol=CERTIFICATE_ACCEPT_TOL)
        return ExistenceResult(
            status=INFEASIBLE if verified else UNVERIFIED,
            solver=self.name,
            iterations=int(run.iterations[j]),
            solve_time=elapsed + time.perf_counter() - start,
            problem=prob,
            feasible=False,
            margin=min(t, 1.0),
            force=None,
            certificate=certificate,
            message="" if verified else "no force found, but the dual certificate did not verify",
        )

    def _existence_no_at(self, prob: ExistenceProblem, v: np.ndarray, iterations: int, elapsed: float):
        """:meth:`_existence_no` of a "no" whose margin a compiled kernel found: its point
        ``v = (z, t)`` (scaled units, the path's last central point) on the problem's own phase I
        arrays (``margins._existence_parts``, the kernel's arithmetic), as the general path's."""
        start = time.perf_counter()
        s0, Sv, u0, Uv, r0, Rv, c0, v_start, X0, N, A, b, scale, q = _existence_parts(prob)
        run = MarginRun(
            v[None].copy(), v[None, -1].copy(), np.full(1, np.nan), np.array([iterations]), np.ones(1, dtype=bool),
            np.zeros(1, dtype=bool),
        )  # fmt: skip
        run.bar = Barrier(s0, Sv, u0, Uv, q, r0, Rv, c0, PULL)  # type: ignore[attr-defined]
        run.start = v_start  # type: ignore[attr-defined]
        t = float(v[-1] * scale)
        return self._existence_no(prob, run, 0, X0, N, A, b, t, elapsed + time.perf_counter() - start)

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
        solvable = set(todo)
        rest = [i for i in range(B) if i not in solvable]
        if todo:
            warm = None if warm_start is None else [warm_start[i] for i in todo]
            if len(todo) == 1 and self.kernel == "numba":  # the single question's lean path
                fast = [_maxdet.solve_one(problems[todo[0]], record_history, None if warm is None else warm[0])]
            else:
                fast = _maxdet.solve_problems([problems[i] for i in todo], self.kernel, record_history, warm)
            elapsed = (time.perf_counter() - start) / B
            for i, out in zip(todo, fast):
                if out is None:
                    rest.append(i)
                    continue
                x, iterations, history = out
                prob = problems[i]
                checked = checked_maxdet_objective(prob, x)
                if checked is None:  # never report a point we cannot vouch for
                    rest.append(i)
                    continue
                value = checked
                results[i] = OptimizationResult(
                    status=OPTIMAL,
                    solver=self.name,
                    iterations=iterations,
                    solve_time=elapsed,
                    problem=prob,
                    objective=value,
                    force=x,
                    history=history,
                )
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
                    status=INFEASIBLE,
                    solver=self.name,
                    iterations=0,
                    solve_time=0.0,
                    problem=prob,
                    objective=np.inf,
                    force=None,
                    history=None,
                    message="the wrench is not in the range of G",
                )
            else:
                solvable.append(i)
        if not solvable:
            return [r for r in results if r is not None]
        sub = [problems[i] for i in solvable]
        run, scales, X0, N, A, b = existence_phase1(self, [existence[i] for i in solvable], stop_when_positive=True)
        p = N.shape[2]
        grasps = [q.grasp for q in sub]
        interior = run.t > 0
        bar = build_barrier(grasps, X0, N, A, b, margin=False)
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
            v, steps, converged = newton_center(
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
                v, steps, ok = newton_center(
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
                    status=status,
                    solver=self.name,
                    iterations=int(iterations[j]),
                    solve_time=elapsed,
                    problem=prob,
                    objective=np.inf if status == INFEASIBLE else np.nan,
                    force=None,
                    history=None,
                    message=msg,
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
                status=status,
                solver=self.name,
                iterations=int(iterations[j]),
                solve_time=elapsed,
                problem=prob,
                objective=objective_value(prob, x),
                force=x,
                history=hist,
            )
        return [r for r in results if r is not None]

    # ---------------------------------------------------------------- capacity
    def _capacity_group(self, problems: Sequence[CapacityProblem], quick: bool = True) -> list[CapacityResult]:
        """Capacity of problems of one shape; ``quick``: a single problem tries
        ``single.capacity_one`` first (not for what the stacked path, the same arithmetic, left)."""
        start = time.perf_counter()
        if quick and len(problems) == 1 and self.kernel == "numba":
            quick = _single.capacity_one(self, problems[0], start)
            if quick is not None:
                return [quick]
        B = len(problems)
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
            scales = np.array([scale_of(Xb[i], Xd[i], ineq[i][1]) for i in range(len(sub))])
            Xb = Xb / scales[:, None]
            Xd = Xd / scales[:, None]
            N = np.concatenate([np.array([g.null_space for g in grasps]), Xd[:, :, None]], axis=2)
            m = grasps[0].m
            A = np.array([q[0] for q in ineq]).reshape(len(sub), -1, m)
            b = np.array([q[1] for q in ineq]).reshape(len(sub), -1) / scales[:, None]
            p = N.shape[2]
            v_start = None
            if self.kernel == "numba":  # every problem by the compiled set-up (alone: a batch of one)
                from . import setup_kernels as _setup

                C = np.stack([g.cones.C for g in grasps])
                D = np.stack([g.cones.D for g in grasps])
                s0, Sv, u0, Uv, r0, Rv, c0, v_start = _setup.capacity_setup_batch(C, D, N, A, Xb, b, PULL)
                bar1 = Barrier(s0, Sv, u0, Uv, grasps[0].cones.q.astype(float), r0, Rv, c0, PULL)
            else:
                bar1 = build_barrier(grasps, Xb, N, A, b, margin=True, pull=PULL)
            run = maximize_margin(
                bar1,
                p,
                stop_when_positive=True,
                gap_tol=self.gap_tol,
                kernel=self.kernel,
                max_iter=self.max_iter,
                start=v_start,
                primal_dual=True,  # its first strictly feasible point with t > 0 is the start of phase II
            )
            interior = run.t > 0
            bar = without_margin(bar1)
            # phase II: max s by the same path following as phase I (tau c.v with c = -e_s),
            # from phase I's strictly feasible point, on the problems with an interior
            v = run.v[:, :p].copy()
            iterations = run.iterations.copy()
            converged = np.zeros(len(sub), dtype=bool)
            unbounded = np.zeros(len(sub), dtype=bool)
            rows = np.flatnonzero(interior)
            if rows.size:
                inner = bar if rows.size == len(sub) else bar.take(rows)
                path = maximize_margin(
                    inner, p - 1, gap_tol=self.gap_tol, kernel=self.kernel, max_iter=self.max_iter, start=v[rows]
                )
                v[rows] = path.v
                iterations[rows] += path.iterations
                converged[rows] = path.converged
                unbounded[rows] = path.unbounded
            elapsed = (time.perf_counter() - start) / B
            for j, i in enumerate(idx):
                prob = sub[j]
                if not interior[j]:
                    if run.t[j] < -self.gap_tol * 10:
                        proof = certificates.capacity_certificate(prob, bar1, run, j, A)
                        results[i] = CapacityResult(
                            status=INFEASIBLE if proof is not None else UNVERIFIED,
                            solver=self.name,
                            iterations=int(iterations[j]),
                            solve_time=elapsed,
                            problem=prob,
                            capacity=-np.inf,
                            force=None,
                            message="no force satisfies the cones and bounds for any s"
                            + ("" if proof is not None else " (found, but the dual certificate did not verify)"),
                        )
                    else:  # a barrier method cannot walk on a set without interior: say so
                        results[i] = CapacityResult(
                            status=NO_INTERIOR,
                            solver=self.name,
                            iterations=int(iterations[j]),
                            solve_time=elapsed,
                            problem=prob,
                            capacity=np.nan,
                            force=None,
                            message="the feasible set has no interior: the barrier method cannot answer",
                        )
                    continue
                if unbounded[j]:
                    results[i] = CapacityResult(
                        status=UNBOUNDED,
                        solver=self.name,
                        iterations=int(iterations[j]),
                        solve_time=elapsed,
                        problem=prob,
                        capacity=np.inf,
                        force=None,
                    )
                    continue
                s_value = float(v[j, -1])
                x = scales[j] * (Xb[j] + N[j] @ v[j])
                status = OPTIMAL if converged[j] else MAX_ITERATIONS
                results[i] = CapacityResult(
                    status=status,
                    solver=self.name,
                    iterations=int(iterations[j]),
                    solve_time=elapsed,
                    problem=prob,
                    capacity=s_value,
                    force=x,
                )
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
                status=OPTIMAL,
                solver=self.name,
                iterations=ex.iterations,
                solve_time=ex.solve_time,
                problem=prob,
                capacity=s0,
                force=ex.force,
                message="the direction is not in the range of G: only one s is possible",
            )
        return CapacityResult(
            status=INFEASIBLE,
            solver=self.name,
            iterations=ex.iterations,
            solve_time=ex.solve_time,
            problem=prob,
            capacity=-np.inf,
            force=None,
            message=ex.message,
        )


def _cone_terms(problem: OptimizationProblem, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every arrow piece of ``x`` at once: its ``s`` and ``u``."""
    cones = problem.grasp.cones
    return cones.C @ x, np.einsum("jam,m->ja", cones.D, x)


def _log_barrier(problem: OptimizationProblem, s: np.ndarray, u: np.ndarray) -> float:
    """``sum_j (q_j - 2) ln s_j + ln(s_j^2 - |u_j|^2)`` (``-inf`` outside the open cones)."""
    delta = s * s - np.einsum("ja,ja->j", u, u)
    if np.any(s <= 0) or np.any(delta <= 0):
        return -np.inf
    return float(np.sum((problem.grasp.cones.q - 2) * np.log(s) + np.log(delta)))


def checked_maxdet_objective(
    problem: OptimizationProblem, x: np.ndarray, compiled: bool | None = None
) -> float | None:
    """``objective_value(problem, x)``, or None where the answer cannot be vouched for: not
    finite, not strictly inside the cones, not in equilibrium or outside the bounds (tolerances
    relative to the force scale)."""
    g = problem.grasp
    A, b, _ = problem.inequalities
    if _compiled_check() if compiled is None else compiled:
        from . import kernels as _kernels

        cones = g.cones
        value = _kernels.checked_objective(
            cones.C, cones.D, cones.q, problem.weight_vector, x, g.G, problem.wrench, A, b, float(g.length_scale)
        )
        return None if math.isnan(value) else float(value)
    if not np.all(np.isfinite(x)):
        return None
    s, u = _cone_terms(problem, x)
    value = float(problem.weight_vector @ x) - _log_barrier(problem, s, u)
    if not np.isfinite(value) or np.any(arrow_margin(s, u) <= 0):
        return None
    scale = max(float(np.abs(x).max()), float(np.abs(problem.wrench).max()), 1e-300)
    if np.linalg.norm(g.G @ x - problem.wrench) > 1e-8 * scale * max(1.0, g.length_scale):
        return None
    if A.size and not bool(np.all(A @ x - b <= 1e-9 * max(scale, float(np.abs(b).max())))):
        return None
    return value


def _compiled_check() -> bool:
    """Whether the compiled vouching check can run (numba importable; asked once)."""
    global _COMPILED_CHECK
    if _COMPILED_CHECK is None:
        from .maxdet import compiled_available

        _COMPILED_CHECK = compiled_available()
    return _COMPILED_CHECK


_COMPILED_CHECK: bool | None = None


def objective_value(problem: OptimizationProblem, x: np.ndarray) -> float:
    """``w^T x - ln det P(x)`` (maxdet) or ``w^T x`` (linear), from the closed forms."""
    value = float(problem.weight_vector @ x)
    if problem.objective == "maxdet":
        value -= _log_barrier(problem, *_cone_terms(problem, x))
    return value


def _closure_arrays(grasps):
    """``X0`` (B, m), ``N`` (B, m, p), normalization flags, the phase I barrier of force closure
    and its starting points ``(B, p + 1)``: per grasp compiled (``margins.closure_one``) where
    numba is installed (the same arrays for a grasp alone or in a batch), else by
    ``build_barrier``."""
    m = grasps[0].m
    B = len(grasps)
    # one grasp: its arrays with a leading axis of 1 as views (the same numbers, no copies)
    stack = (lambda arrays: arrays[0][None]) if B == 1 else np.array
    if not _maxdet.compiled_available():
        bases = [closure_basis(g) for g in grasps]
        X0a = stack([basis[0] for basis in bases])
        Na = stack([basis[1] for basis in bases])
        bar = build_barrier(grasps, X0a, Na, np.zeros((B, 0, m)), np.zeros((B, 0)), margin=True)
        return X0a, Na, [basis[2] for basis in bases], bar, initial_margin_point(bar, Na.shape[2])
    parts = [closure_one(g) for g in grasps]
    X0a, Na, s0, Sv, u0, Uv, v0 = (stack([part[i] for part in parts]) for i in (0, 1, 3, 4, 5, 6, 7))
    p = Sv.shape[2]
    bar = Barrier(s0, Sv, u0, Uv, parts[0][8], np.zeros((B, 0)), np.zeros((B, 0, p)), np.zeros((B, p)), 0.0)
    return X0a, Na, [part[2] for part in parts], bar, v0


def closure_setup(grasp):
    """:func:`_closure_arrays` of one grasp (cached on the grasp: it depends on the grasp alone;
    nothing downstream writes into these arrays)."""
    return on_grasp(grasp, "_closure_setup", lambda g: _closure_arrays([g]))


def grouped(problems, solve_group, key):
    """Solve problems in groups of identical shape, returning results in input order."""
    groups: dict = {}
    for i, p in enumerate(problems):
        groups.setdefault(key(p), []).append(i)
    results: list = [None] * len(problems)
    for indices in groups.values():
        for i, r in zip(indices, solve_group([problems[i] for i in indices])):
            results[i] = r
    return results
