"""The native backend: barrier and primal-dual methods on the closed-form arrow-block barriers."""

from .parametrized import MaxdetBatchSolver, MaxdetSolver
from .solver import NativeSolver, objective_value

__all__ = ["MaxdetBatchSolver", "MaxdetSolver", "NativeSolver", "objective_value"]
