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


def check_force_closure(grasp: Grasp, solver: str | Solver = "auto", **options: Any) -> ForceClosureResult:
    """Does the grasp resist every object wrench? Margin ``t*`` and the internal force."""
    return get_solver(solver, **options).force_closure(ForceClosureProblem(grasp))


def check_existence(
    grasp: Grasp,
    wrench: Sequence[float] | np.ndarray,
    bounds: Bounds | None = None,
    solver: str | Solver = "auto",
    **options: Any,
) -> ExistenceResult:
    """Can the contacts apply ``wrench`` [N, N m] within the cones and bounds?"""
    problem = ExistenceProblem(grasp, bounds or NO_BOUNDS, np.asarray(wrench, dtype=float))
    return get_solver(solver, **options).existence(problem)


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
    return get_solver(solver, **options).optimization(problem)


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
    return get_solver(solver, **options).capacity(problem)
