"""Arrays in, arrays out: the four questions for one contact layout, asked many times.

A control loop or a grasp synthesis asks the same questions of contacts that move: the same
models and friction, new positions and normals each time. :class:`GraspLoop` checks the layout
once (models, ``mu``, ``mu_t``, bounds) and then takes plain arrays, ``(k, 3)`` for one grasp or
``(B, k, 3)`` for a batch, and returns numbers: a float per grasp, or an array of them (NaN
where the solver could not decide; :attr:`GraspLoop.last_results` keeps the result objects of
the last call, with their statuses, messages and certificates).

What is built once per layout and reused by every grasp of it: the contact layout (where each
contact's components sit), the stacked cone pieces, the MAXDET piece maps and shapes (kept per
models and friction coefficients by the native solver), and the bound rows when the bounds are
fixed. A batch is solved by the solver's batch methods: stacked SVDs and closure bases, one
compiled call for all problems.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..solvers import Solver
from .contacts import friction_parameters, layout_of
from .exceptions import InvalidInputError
from .grasp import Grasp
from .problems import NO_BOUNDS, Bounds, CapacityProblem, ExistenceProblem, ForceClosureProblem, OptimizationProblem
from .results import INFEASIBLE, OPTIMAL, UNBOUNDED
from .solve import _backend


class GraspLoop:
    """The questions of one contact layout on plain arrays (module docstring).

    models: one contact model per contact; mu, mu_t: one value for all or one per contact
    (``mu_t`` [m] required for soft fingers); bounds: the bounds of every question (None: none;
    a call's ``bounds=`` replaces them, e.g. effort bounds whose ``J`` moves with the posture);
    solver, options: as for the one-call functions (default ``auto``, built once).
    """

    def __init__(
        self,
        models: Sequence[str],
        mu: Sequence[float] | float = 0.5,
        mu_t: Sequence[float | None] | float | None = None,
        bounds: Bounds | None = None,
        solver: str | Solver = "auto",
        **options: Any,
    ) -> None:
        models = tuple(models)
        if not models:
            raise InvalidInputError("models", [], "a grasp needs at least one contact")
        self.layout = layout_of(models)
        k = len(models)
        mus = [mu] * k if np.ndim(mu) == 0 else list(mu)  # type: ignore[arg-type]
        mu_ts = [mu_t] * k if mu_t is None or np.ndim(mu_t) == 0 else list(mu_t)  # type: ignore[arg-type]
        if not len(mus) == len(mu_ts) == k:
            raise InvalidInputError("mu", mu, f"needs one value for all contacts or one per contact ({k})")
        checked = [
            friction_parameters(m, a, b, f"contacts[{i}].") for i, (m, a, b) in enumerate(zip(models, mus, mu_ts))
        ]
        self.mu = tuple(a for a, _ in checked)
        self.mu_t = tuple(b for _, b in checked)
        if bounds is not None and not isinstance(bounds, Bounds):
            raise InvalidInputError("bounds", bounds, "must be a Bounds or None")
        self.bounds = bounds or NO_BOUNDS
        self.solver = _backend(solver, options)
        self._warm = getattr(self.solver, "name", "") in ("auto", "native")  # backends that take warm starts
        self._pending: Any = None
        self._results: list[Any] = []
        self._last_force: dict[int, np.ndarray] = {}

    @property
    def models(self) -> tuple[str, ...]:
        return self.layout.models

    @property
    def k(self) -> int:
        """Number of contacts."""
        return self.layout.k

    @property
    def m(self) -> int:
        """Number of contact wrench components (the length of a force ``x``)."""
        return self.layout.m

    # ---------------------------------------------------------------- grasps
    def grasp(self, positions: np.ndarray, normals: np.ndarray) -> Grasp:
        """The :class:`Grasp` of one set of contacts: positions ``(k, 3)`` [m] about the object's
        reference point, inward normals ``(k, 3)`` (any non-zero length)."""
        P, N = self._arrays(positions, normals)
        if P.ndim != 2:
            raise InvalidInputError("positions", list(P.shape), f"must be ({self.k}, 3) for one grasp")
        return Grasp.assemble(P, N, self.layout, self.mu, self.mu_t)

    def grasps(self, positions: np.ndarray, normals: np.ndarray) -> list[Grasp]:
        """The grasps of ``(B, k, 3)`` positions and normals (or one ``(k, 3)`` grasp)."""
        P, N = self._arrays(positions, normals)
        if P.ndim == 2:
            return [Grasp.assemble(P, N, self.layout, self.mu, self.mu_t)]
        return [Grasp.assemble(P[i], N[i], self.layout, self.mu, self.mu_t) for i in range(P.shape[0])]

    def _arrays(self, positions: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        P = np.asarray(positions, dtype=float)
        N = np.asarray(normals, dtype=float)
        k = self.k
        for name, a in (("positions", P), ("normals", N)):
            if a.ndim not in (2, 3) or a.shape[-2:] != (k, 3):
                raise InvalidInputError(name, list(a.shape), f"must be ({k}, 3) or (B, {k}, 3)")
            if not np.isfinite(a).all():
                raise InvalidInputError(name, a.tolist(), "must be finite")
        if P.shape != N.shape:
            raise InvalidInputError("normals", list(N.shape), f"must have the shape of positions {list(P.shape)}")
        lengths = np.einsum("...i,...i->...", N, N)
        if not (lengths >= 1e-24).all():
            where = np.argwhere(~(lengths >= 1e-24))[0]
            raise InvalidInputError(
                f"normals[{', '.join(map(str, where))}]", N[tuple(where)].tolist(), "must be non-zero"
            )
        return P, N

    # ---------------------------------------------------------------- the questions
    def force_closure(self, positions: np.ndarray, normals: np.ndarray) -> float | np.ndarray:
        """Force-closure margin ``t*`` (``> 0``: force closure) per grasp."""
        if np.ndim(positions) == 3 and self._arrays_path():
            return self._force_closure_arrays(positions, normals)
        grasps, single = self._grasps(positions, normals)
        problems = [ForceClosureProblem(g) for g in grasps]
        results = [self.solver.force_closure(problems[0])] if single else self.solver.force_closure_batch(problems)
        return self._out(results, single, lambda r: r.margin, (OPTIMAL,))

    def existence(
        self, positions: np.ndarray, normals: np.ndarray, wrench: np.ndarray, bounds: Any = None
    ) -> float | np.ndarray:
        """Existence margin ``t*`` (``>= 0``: the contacts can apply ``wrench`` [N, N m] within the
        cones and bounds; capped at 1) per grasp; ``wrench`` ``(6,)`` or one per grasp ``(B, 6)``."""
        if np.ndim(positions) == 3 and (bounds is None or isinstance(bounds, Bounds)) and self._arrays_path():
            return self._existence_arrays(positions, normals, wrench, bounds or self.bounds)
        grasps, single = self._grasps(positions, normals)
        W = self._per_grasp(wrench, len(grasps), "wrench")
        Bs = self._bounds(bounds, len(grasps))
        problems = [ExistenceProblem(g, b, w) for g, b, w in zip(grasps, Bs, W)]
        results = [self.solver.existence(problems[0])] if single else self.solver.existence_batch(problems)
        return self._out(results, single, lambda r: r.margin, (OPTIMAL, INFEASIBLE))

    def optimal_forces(
        self,
        positions: np.ndarray,
        normals: np.ndarray,
        wrench: np.ndarray,
        bounds: Any = None,
        warm_start: bool = False,
    ) -> np.ndarray:
        """The MAXDET contact wrench ``x`` ``(m,)`` (or ``(B, m)``) [N, N m] producing ``wrench``;
        a row of NaN where there is none (infeasible) or the solver could not decide. With
        ``warm_start``, grasp ``i`` of a call starts from the answer of grasp ``i`` of the last
        call (when still strictly inside the cones). The native MAXDET method gains little from
        it (on a drifting box grasp 10.3 iterations on average against 11 cold, some calls more):
        off by default."""
        if (
            np.ndim(positions) == 3
            and not warm_start
            and (bounds is None or isinstance(bounds, Bounds))
            and self._arrays_path()
            and getattr(getattr(self.solver, "native", self.solver), "maxdet", "") == "primal-dual"
        ):
            return self._optimal_forces_arrays(positions, normals, wrench, bounds or self.bounds)
        grasps, single = self._grasps(positions, normals)
        W = self._per_grasp(wrench, len(grasps), "wrench")
        Bs = self._bounds(bounds, len(grasps))
        problems = [OptimizationProblem(g, b, w) for g, b, w in zip(grasps, Bs, W)]
        warm = [self._last_force.get(i) for i in range(len(problems))] if warm_start and self._warm else None
        if warm is not None and all(x is None for x in warm):
            warm = None
        results = self.solver.optimization_batch(problems, warm_start=warm)
        self.last_results = list(results)
        out = np.full((len(results), self.m), np.nan)
        self._last_force = {}
        for i, r in enumerate(results):
            if r.status == OPTIMAL and r.force is not None:
                out[i] = r.force
                self._last_force[i] = r.force
        return out[0] if single else out

    def capacity(
        self,
        positions: np.ndarray,
        normals: np.ndarray,
        direction: np.ndarray,
        base_wrench: np.ndarray | None = None,
        bounds: Any = None,
    ) -> float | np.ndarray:
        """Wrench capacity ``s*``: the largest ``s`` with ``base_wrench + s direction`` feasible,
        per grasp (``-inf``: none; ``inf``: unbounded)."""
        if np.ndim(positions) == 3 and (bounds is None or isinstance(bounds, Bounds)) and self._arrays_path():
            return self._capacity_arrays(positions, normals, direction, base_wrench, bounds or self.bounds)
        grasps, single = self._grasps(positions, normals)
        D = self._per_grasp(direction, len(grasps), "direction")
        F0 = self._per_grasp(np.zeros(6) if base_wrench is None else base_wrench, len(grasps), "base_wrench")
        Bs = self._bounds(bounds, len(grasps))
        problems = [CapacityProblem(g, b, d, f) for g, b, d, f in zip(grasps, Bs, D, F0)]
        results = [self.solver.capacity(problems[0])] if single else self.solver.capacity_batch(problems)
        return self._out(results, single, lambda r: r.capacity, (OPTIMAL, INFEASIBLE, UNBOUNDED))

    # ---------------------------------------------------------------- batches on arrays
    def _arrays_path(self) -> bool:
        """Whether batches go to ``solvers.native.arrays`` (the native kernels, numba)."""
        native = getattr(self.solver, "native", self.solver)
        if getattr(native, "name", "") != "native" or getattr(native, "kernel", "") != "numba":
            return False
        from ..solvers.native import margins

        return margins.PRIMAL_DUAL

    def _force_closure_arrays(self, positions: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """Force closure of a batch without ``Grasp`` objects (``solvers.native.arrays``); the
        grasps it does not answer go the general way. ``last_results`` are built when read."""
        from ..solvers.native import stacked
        from ..solvers.native.arrays import force_closure_arrays

        P, N = self._arrays(positions, normals)
        native = getattr(self.solver, "native", self.solver)
        start = time.perf_counter()
        out = force_closure_arrays(P, N, self.layout, self.mu, self.mu_t, native.gap_tol, native.max_iter)
        elapsed = (time.perf_counter() - start) / max(P.shape[0], 1)
        margins, general = self._answer_rest(
            out, P, N, lambda g, i: ForceClosureProblem(g), self.solver.force_closure_batch, (OPTIMAL,)
        )
        self._pending = lambda: self._results_of(
            general,
            P.shape[0],
            lambda i: stacked.closure_result(native, out, i, ForceClosureProblem(self.grasp(P[i], N[i])), elapsed),
        )
        return margins

    def _existence_arrays(self, positions: np.ndarray, normals: np.ndarray, wrench: Any, bounds: Bounds) -> np.ndarray:
        """Existence of a batch without ``Grasp`` objects (``solvers.native.arrays``): its "yes"
        answers; a "no" (with its certificate) and what it does not answer go the general way."""
        from ..solvers.native import stacked
        from ..solvers.native.arrays import existence_arrays

        P, N = self._arrays(positions, normals)
        W = np.ascontiguousarray(self._per_grasp(wrench, P.shape[0], "wrench"))
        native = getattr(self.solver, "native", self.solver)
        start = time.perf_counter()
        out = existence_arrays(P, N, W, self.layout, self.mu, self.mu_t, bounds, native.gap_tol, native.max_iter)
        elapsed = (time.perf_counter() - start) / max(P.shape[0], 1)
        margins, general = self._answer_rest(
            out,
            P,
            N,
            lambda g, i: ExistenceProblem(g, bounds, W[i]),
            self.solver.existence_batch,
            (OPTIMAL, INFEASIBLE),
        )
        self._pending = lambda: self._results_of(
            general,
            P.shape[0],
            lambda i: stacked.existence_result(
                native, out, i, ExistenceProblem(self.grasp(P[i], N[i]), bounds, W[i]), elapsed
            ),
        )
        return margins

    def _answer_rest(
        self,
        out: Any,
        P: np.ndarray,
        N: np.ndarray,
        make: Any,
        run: Any,
        decided: tuple[str, ...],
        field: str = "margin",
    ) -> tuple[np.ndarray, dict[int, Any]]:
        """The grasps a batch on arrays did not answer (``out.answered`` False), by the general
        path (``make(grasp, i)`` their problems, ``run`` the batch method): every value
        (``out``'s and the results' ``field``; NaN where not ``decided``) and those grasps'
        results by index."""
        values = getattr(out, field).copy()
        rest = np.flatnonzero(~out.answered)
        general: dict[int, Any] = {}
        if rest.size:
            problems = [make(g, i) for g, i in zip(self.grasps(P[rest], N[rest]), rest.tolist())]
            for i, r in zip(rest.tolist(), run(problems)):
                general[i] = r
                values[i] = float(getattr(r, field)) if r.status in decided else np.nan
        return values, general

    def _capacity_arrays(
        self, positions: np.ndarray, normals: np.ndarray, direction: Any, base_wrench: Any, bounds: Bounds
    ) -> np.ndarray:
        """Wrench capacities of a batch without ``Grasp`` objects (``solvers.native.arrays``): where
        the primal-dual method answers both phases; the rest goes the general way."""
        from ..solvers.native import stacked
        from ..solvers.native.arrays import capacity_factored, factor, rows_of

        P, N = self._arrays(positions, normals)
        B = P.shape[0]
        D = np.ascontiguousarray(self._per_grasp(direction, B, "direction"))
        base = np.zeros(6) if base_wrench is None else base_wrench
        F0 = np.ascontiguousarray(self._per_grasp(base, B, "base_wrench"))
        native = getattr(self.solver, "native", self.solver)
        start = time.perf_counter()
        A, b = rows_of(bounds, self.m, B)
        f = factor(P, N, self.layout)
        out = capacity_factored(f, D, F0, self.layout, self.mu, self.mu_t, A, b, native.gap_tol, native.max_iter)
        elapsed = (time.perf_counter() - start) / max(B, 1)
        values, general = self._answer_rest(
            out,
            P,
            N,
            lambda g, i: CapacityProblem(g, bounds, D[i], F0[i]),
            self.solver.capacity_batch,
            (OPTIMAL, INFEASIBLE, UNBOUNDED),
            "capacity",
        )
        self._pending = lambda: self._results_of(
            general,
            B,
            lambda i: stacked.capacity_result(
                native, out, i, CapacityProblem(self.grasp(P[i], N[i]), bounds, D[i], F0[i]), elapsed
            ),
        )
        return values

    def _optimal_forces_arrays(
        self, positions: np.ndarray, normals: np.ndarray, wrench: Any, bounds: Bounds
    ) -> np.ndarray:
        """MAXDET forces of a batch without ``Grasp`` objects (``solvers.native.arrays``): where
        the primal-dual method converges to a point the solver vouches for (the compiled check of
        ``checked_maxdet_objective``, on the same arrays); the rest goes the general way."""
        from ..solvers.native import kernels, stacked
        from ..solvers.native.arrays import factor, length_scales, maxdet_factored
        from .cones import stack_friction_layout

        P, N = self._arrays(positions, normals)
        B, m = P.shape[0], self.m
        W = np.ascontiguousarray(self._per_grasp(wrench, B, "wrench"))
        native = getattr(self.solver, "native", self.solver)
        start = time.perf_counter()
        friction = tuple(zip(self.layout.models, self.mu, self.mu_t))
        A, b, _ = bounds.inequalities(m)
        weights = np.zeros((B, m))
        weights[:, self.layout.offsets[:-1] + 2] = 1.0  # OptimizationProblem's default: 1 per normal
        f = factor(P, N, self.layout)
        out = maxdet_factored(f, W, weights, self.layout, friction, [(A, b)] * B)
        cones, L = stack_friction_layout(friction), length_scales(P)
        objective = np.full(B, np.nan)
        for i in np.flatnonzero(out.answered).tolist():  # never report a point we cannot vouch for
            objective[i] = kernels.checked_objective(
                cones.C, cones.D, cones.q, weights[i], out.force[i], f.G[i], W[i], A, b, float(L[i])
            )
        vouched = np.isfinite(objective)
        elapsed = (time.perf_counter() - start) / max(B, 1)
        forces = np.where(vouched[:, None], out.force, np.nan)
        general: dict[int, Any] = {}
        rest = np.flatnonzero(~vouched)
        if rest.size:
            problems = [OptimizationProblem(g, bounds, W[i]) for g, i in zip(self.grasps(P[rest], N[rest]), rest)]
            for i, r in zip(rest.tolist(), self.solver.optimization_batch(problems)):
                general[i] = r
                if r.status == OPTIMAL and r.force is not None:
                    forces[i] = r.force
        self._last_force = {i: forces[i] for i in range(B) if not np.isnan(forces[i]).any()}
        self._pending = lambda: self._results_of(
            general,
            B,
            lambda i: stacked.maxdet_result(
                native,
                out,
                i,
                OptimizationProblem(self.grasp(P[i], N[i]), bounds, W[i]),
                float(objective[i]),
                elapsed,
            ),
        )
        return forces

    @property
    def last_results(self) -> list[Any]:
        """The result objects of the last call (built on first read after a batch on arrays)."""
        if self._pending is not None:
            self._results = self._pending()
            self._pending = None
        return self._results

    @last_results.setter
    def last_results(self, value: list[Any]) -> None:
        self._pending = None
        self._results = value

    @staticmethod
    def _results_of(general: dict[int, Any], B: int, build: Any) -> list[Any]:
        """The result objects of a batch on arrays: the general path's where it answered
        (``general``, by index), ``build(i)`` elsewhere."""
        return [general[i] if i in general else build(i) for i in range(B)]

    # ---------------------------------------------------------------- helpers
    def _grasps(self, positions: np.ndarray, normals: np.ndarray) -> tuple[list[Grasp], bool]:
        single = np.ndim(positions) == 2
        return self.grasps(positions, normals), single

    def _per_grasp(self, value: Any, B: int, name: str) -> np.ndarray:
        V = np.asarray(value, dtype=float)
        if V.shape == (6,):
            return np.broadcast_to(V, (B, 6))
        if V.shape != (B, 6):
            raise InvalidInputError(name, list(V.shape), f"must be (6,) or one per grasp ({B}, 6)")
        return V

    def _bounds(self, bounds: Any, B: int) -> list[Bounds]:
        if bounds is None:
            return [self.bounds] * B
        if isinstance(bounds, Bounds):
            return [bounds] * B
        out = list(bounds)
        if len(out) != B or not all(isinstance(b, Bounds) for b in out):
            raise InvalidInputError("bounds", type(bounds).__name__, f"must be a Bounds or {B} of them")
        return out

    def _out(self, results: list[Any], single: bool, value: Any, decided: tuple[str, ...]) -> float | np.ndarray:
        self.last_results = list(results)
        out = np.array([float(value(r)) if r.status in decided else np.nan for r in results])
        return float(out[0]) if single else out
