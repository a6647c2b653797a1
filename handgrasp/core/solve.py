"""The grasp problems in one call each: build the problem, pick a backend, solve."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..solvers import Solver, get_solver
from .grasp import Grasp
from .problems import (
    NO_BOUNDS,
    Bounds,
    CapacityProblem,
    ExistenceProblem,
    ForceClosureProblem,
    Objective,
    OptimizationProblem,
)
from .results import CapacityResult, ExistenceResult, ForceClosureResult, OptimizationResult

#: The ``auto`` and ``native`` backends of the one-call functions without options, built once
#: (keyed by name and by whether the numba kernels are available, which decides their
#: ``kernel``): building one costs about 18 us, more than a small force-closure solve. Both keep
#: only their options (``auto`` also the cvxpy backend it builds on its first fallback, which
#: keeps only its own): sharing them between calls changes nothing.
_DEFAULT_BACKENDS: dict[tuple[str, bool], Solver] = {}


def _backend(solver: str | Solver, options: dict[str, Any]) -> Solver:
    """``get_solver(solver, **options)``; without options ``auto`` and ``native`` are built once."""
    if isinstance(solver, str) and solver in ("auto", "native") and not options:
        from ..solvers.native.maxdet import compiled_available

        key = (solver, compiled_available())
        backend = _DEFAULT_BACKENDS.get(key)
        if backend is None:
            backend = _DEFAULT_BACKENDS[key] = get_solver(solver)
        return backend
    return get_solver(solver, **options)


def check_force_closure(grasp: Grasp, solver: str | Solver = "auto", **options: Any) -> ForceClosureResult:
    """Does the grasp resist every object wrench? Margin ``t*`` and the internal force."""
    return _backend(solver, options).force_closure(ForceClosureProblem(grasp))


def check_existence(
    grasp: Grasp,
    wrench: Sequence[float] | np.ndarray,
    bounds: Bounds | None = None,
    solver: str | Solver = "auto",
    **options: Any,
) -> ExistenceResult:
    """Can the contacts apply ``wrench`` [N, N m] within the cones and bounds?"""
    problem = ExistenceProblem(grasp, bounds or NO_BOUNDS, np.asarray(wrench, dtype=float))
    return _backend(solver, options).existence(problem)


def optimize_forces(
    grasp: Grasp,
    wrench: Sequence[float] | np.ndarray,
    bounds: Bounds | None = None,
    weights: Sequence[float] | np.ndarray | None = None,
    objective: Objective = "maxdet",
    solver: str | Solver = "auto",
    **options: Any,
) -> OptimizationResult:
    """The optimal contact wrench: ``min w^T x - ln det P(x)`` s.t. ``G x = F`` and the bounds."""
    problem = OptimizationProblem(grasp, bounds or NO_BOUNDS, np.asarray(wrench, dtype=float), weights, objective)
    return _backend(solver, options).optimization(problem)


def wrench_capacity(
    grasp: Grasp,
    direction: Sequence[float] | np.ndarray,
    bounds: Bounds | None = None,
    base_wrench: Sequence[float] | np.ndarray | None = None,
    solver: str | Solver = "auto",
    **options: Any,
) -> CapacityResult:
    """The largest ``s`` such that ``base_wrench + s * direction`` is feasible."""
    problem = CapacityProblem(
        grasp,
        bounds or NO_BOUNDS,
        np.asarray(direction, dtype=float),
        np.zeros(6) if base_wrench is None else np.asarray(base_wrench, dtype=float),
    )
    return _backend(solver, options).capacity(problem)
