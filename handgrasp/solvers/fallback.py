"""The ``auto`` backend: the native solver, and cvxpy where native cannot decide.

This is the one place where a fallback policy lives; no backend calls another one itself.
The policy: every problem goes to :class:`~handgrasp.solvers.native.NativeSolver` first. Where
native's status is in :data:`FALLBACK_STATUSES` for that kind of problem, the same problem is
asked of :class:`~handgrasp.solvers.cvxpy_backend.CvxpySolver` (Clarabel) and cvxpy's result
is returned instead; its ``solver`` field says ``"cvxpy"``, and its message says why. Without
cvxpy installed, native's undecided result is returned as it is.

- capacity ``no_interior``: the feasible set has no interior (the capacity is often 0: the
  direction leaves the cones' image at once); a barrier method cannot walk on it;
- ``unverified`` (existence, capacity): native found no force but its certificate did not
  verify, so it gives no "no"; cvxpy's conic dual may give one.

A capacity goes to Clarabel itself (:mod:`~handgrasp.solvers.clarabel_direct`: the same conic
program without cvxpy's modelling layer, about 0.5 ms instead of 7 ms) unless ``cvxpy_options``
ask for what only cvxpy does (another solver, extra constraints, solver options); its
``solver`` field then says ``"clarabel"``.

Iteration limits (``max_iterations``) and numerical errors are not passed on: they are
reported, so that a user sees them (the CLI exits 3).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..core.problems import CapacityProblem, ExistenceProblem, ForceClosureProblem, OptimizationProblem
from ..core.results import (
    NO_INTERIOR,
    UNVERIFIED,
    CapacityResult,
    ExistenceResult,
    ForceClosureResult,
    OptimizationResult,
)
from .native import NativeSolver

#: Per kind of problem, the native statuses that are asked of cvxpy.
FALLBACK_STATUSES: dict[str, frozenset[str]] = {
    "force_closure": frozenset(),
    "existence": frozenset({UNVERIFIED}),
    "optimization": frozenset(),
    "capacity": frozenset({NO_INTERIOR, UNVERIFIED}),
}


class FallbackSolver:
    """Native first; cvxpy for the statuses of :data:`FALLBACK_STATUSES` (module docstring).

    options: passed to ``NativeSolver``; cvxpy_options: to ``CvxpySolver`` (built when needed).
    """

    name = "auto"

    def __init__(self, cvxpy_options: dict[str, Any] | None = None, **options: Any) -> None:
        self.native = NativeSolver(**options)
        self.cvxpy_options = dict(cvxpy_options or {})
        self._cvxpy: Any = None

    def _reference(self) -> Any:
        if self._cvxpy is None:
            from .cvxpy_backend import CvxpySolver  # imported only when a fallback is needed

            self._cvxpy = CvxpySolver(**self.cvxpy_options)
        return self._cvxpy

    def _settle(self, kind: str, problems: Sequence[Any], results: list[Any]) -> list[Any]:
        statuses = FALLBACK_STATUSES[kind]
        out = list(results)
        for i, (problem, result) in enumerate(zip(problems, results)):
            if result.status not in statuses:
                continue
            if kind == "capacity" and self._direct_capacity():
                from .clarabel_direct import capacity

                answer = capacity(problem, self.cvxpy_options.get("tol"))
                out[i] = _noted(answer, f"native: {result.status} ({result.message}); answered by Clarabel")
                continue
            try:
                reference = self._reference()
            except ImportError:
                return out  # no cvxpy: native's undecided answer stands
            answer = getattr(reference, kind)(problem)
            out[i] = _noted(answer, f"native: {result.status} ({result.message}); answered by cvxpy")
        return out

    def _direct_capacity(self) -> bool:
        """Does a capacity go to Clarabel itself? Yes unless the cvxpy options name another
        solver, extra constraints or solver options, or Clarabel is not installed."""
        options = self.cvxpy_options
        if str(options.get("solver", "CLARABEL")).upper() != "CLARABEL":
            return False
        if options.get("constraints") is not None or options.get("solver_options"):
            return False
        try:
            import clarabel  # noqa: F401
        except ImportError:
            return False
        return True

    # ---------------------------------------------------------------- single problems
    def force_closure(self, problem: ForceClosureProblem) -> ForceClosureResult:
        return self._settle("force_closure", [problem], [self.native.force_closure(problem)])[0]

    def existence(self, problem: ExistenceProblem) -> ExistenceResult:
        return self._settle("existence", [problem], [self.native.existence(problem)])[0]

    def optimization(self, problem: OptimizationProblem, **kwargs: Any) -> OptimizationResult:
        return self._settle("optimization", [problem], [self.native.optimization(problem, **kwargs)])[0]

    def capacity(self, problem: CapacityProblem) -> CapacityResult:
        return self._settle("capacity", [problem], [self.native.capacity(problem)])[0]

    # ---------------------------------------------------------------- batches (the sweep's)
    def force_closure_batch(self, problems: Sequence[ForceClosureProblem]) -> list[ForceClosureResult]:
        return self._settle("force_closure", problems, self.native.force_closure_batch(problems))

    def existence_batch(self, problems: Sequence[ExistenceProblem]) -> list[ExistenceResult]:
        return self._settle("existence", problems, self.native.existence_batch(problems))

    def optimization_batch(self, problems: Sequence[OptimizationProblem], **kwargs: Any) -> list[OptimizationResult]:
        return self._settle("optimization", problems, self.native.optimization_batch(problems, **kwargs))

    def capacity_batch(self, problems: Sequence[CapacityProblem]) -> list[CapacityResult]:
        return self._settle("capacity", problems, self.native.capacity_batch(problems))

    def parametrized_maxdet(self, problem: OptimizationProblem, **kwargs: Any) -> Any:
        return self.native.parametrized_maxdet(problem, **kwargs)

    def __getattr__(self, name: str) -> Any:  # gap_tol, kernel, ...: the native solver's settings
        if name.startswith("__") or name == "native":
            raise AttributeError(name)
        return getattr(self.native, name)


def _noted(result: Any, note: str) -> Any:
    from dataclasses import replace

    message = f"{result.message}; {note}" if result.message else note
    return replace(result, message=message)
