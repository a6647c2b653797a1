"""The native backend: barrier and primal-dual methods on the closed-form arrow-block barriers."""

from .solver import MaxdetBatchSolver, MaxdetSolver, NativeSolver, objective_value

__all__ = ["MaxdetBatchSolver", "MaxdetSolver", "NativeSolver", "objective_value"]
