"""Reusable native MAXDET models: one grasp solved many times (``MaxdetSolver``) and many grasps
of one shape solved together (``MaxdetBatchSolver``), on the primal-dual method of ``maxdet.py``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ...core.cones import arrow_margin
from ...core.exceptions import InvalidInputError
from ...core.grasp import wrenches_in_range
from ...core.problems import Bounds, OptimizationProblem
from ...core.results import INFEASIBLE, OPTIMAL, OptimizationResult
from . import maxdet as _maxdet

if TYPE_CHECKING:
    from .solver import NativeSolver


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
        self.solver = solver or _native(self.kernel)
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
            return INFEASIBLE, None, np.inf, 0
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
            and strictly_inside(cones.C[None], cones.D[None], x[None])[0]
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
            status=status,
            solver=self.solver.name,
            iterations=iterations,
            solve_time=time.perf_counter() - started,
            problem=problem,
            objective=objective,
            force=x,
            history=None,
            message=self.message,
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
        keys = {maxdet_key(t) for t in templates}
        if len(keys) != 1:
            raise InvalidInputError("templates", len(keys), "must share contact models, rank of G and bound layout")
        if templates[0].objective != "maxdet":
            raise InvalidInputError("objective", templates[0].objective, "MaxdetBatchSolver needs 'maxdet'")
        self.templates = templates
        self.kernel = _maxdet.resolve_kernel(kernel)
        self.warm_start = bool(warm_start)
        self.solver = solver or _native(self.kernel)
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
        in_range = wrenches_in_range(self._G, self._pinv, self._rw, F)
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
        converged = (codes == _maxdet.CONVERGED) & in_range & np.isfinite(obj) & strictly_inside(C, D, X)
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


def maxdet_key(p: OptimizationProblem) -> tuple:
    A, _, _ = p.inequalities
    box = (A != 0).sum(axis=1) == 1
    box &= np.abs(A).max(axis=1, initial=0.0) == 1.0
    return (p.grasp.models, p.grasp.rank, A.shape[0], int((~box).sum()))


def strictly_inside(C: np.ndarray, D: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Per problem: is every arrow piece ``s > |u|`` at ``X`` (B, m)? C (B, np, m), D (B, np, 3, m)."""
    s = np.einsum("bjm,bm->bj", C, X)
    u = np.einsum("bjam,bm->bja", D, X)
    with np.errstate(invalid="ignore"):
        return np.all(arrow_margin(s, u) > 0, axis=1) & np.all(np.isfinite(X), axis=1)


def _native(kernel: str) -> NativeSolver:
    from .solver import NativeSolver  # solver.py builds these models: import it when used

    return NativeSolver(kernel=kernel)
