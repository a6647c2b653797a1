"""Solver backends, chosen by name; each takes the problems of ``handgrasp.core.problems``.

A backend is a class with ``force_closure``, ``existence``, ``optimization`` and
``capacity`` methods (one problem in, one result out). Backends are imported only when
asked for, so ``import handgrasp`` never imports cvxpy or ProxSuite. ``auto`` (the default of
the one-call functions, ``analyze`` and the CLI) is native with the fallback to cvxpy of
``fallback.py``: the one place where one backend hands a problem to another.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any, Protocol

from ..core.exceptions import SolverNotAvailableError, UnknownSolverError
from ..core.problems import CapacityProblem, ExistenceProblem, ForceClosureProblem, OptimizationProblem
from ..core.results import CapacityResult, ExistenceResult, ForceClosureResult, OptimizationResult

#: name -> (module, class, pip requirement that provides it)
BACKENDS: dict[str, tuple[str, str, str]] = {
    "auto": ("handgrasp.solvers.fallback", "FallbackSolver", "numpy"),
    "native": ("handgrasp.solvers.native", "NativeSolver", "numpy"),
    "cvxpy": ("handgrasp.solvers.cvxpy_backend", "CvxpySolver", "cvxpy clarabel"),
    "linearized": ("handgrasp.solvers.linearized", "LinearizedSolver", "proxsuite"),
}


class Solver(Protocol):
    name: str

    def force_closure(self, problem: ForceClosureProblem) -> ForceClosureResult: ...

    def existence(self, problem: ExistenceProblem) -> ExistenceResult: ...

    def optimization(self, problem: OptimizationProblem) -> OptimizationResult: ...

    def capacity(self, problem: CapacityProblem) -> CapacityResult: ...


def get_solver(name: str = "auto", **options: Any) -> Solver:
    """The backend called ``name`` (``auto``, ``native``, ``cvxpy``, ``linearized``), built with ``options``."""
    if isinstance(name, str) is False:  # an already built backend
        return name  # type: ignore[return-value]
    try:
        module_name, class_name, requirement = BACKENDS[name]
    except KeyError:
        raise UnknownSolverError(f"solver: unknown solver {name!r}; choose one of {', '.join(BACKENDS)}") from None
    try:
        module = import_module(module_name)
    except ImportError as err:
        raise SolverNotAvailableError(
            f"solver {name!r} needs {requirement}: pip install {requirement} ({err})"
        ) from err
    return getattr(module, class_name)(**options)
