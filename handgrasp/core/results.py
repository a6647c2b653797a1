"""Results of the grasp problems: frozen dataclasses that can recheck themselves.

Every result keeps the problem it answers, so ``result.check()`` recomputes
``G x = F``, every cone and every bound from the problem data alone, independently of the
solver that produced it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .cones import cone_margin, dual_cone_margin
from .grasp import Grasp
from .problems import (
    Bounds,
    CapacityProblem,
    ExistenceProblem,
    ForceClosureProblem,
    OptimizationProblem,
)

#: Status words shared by every backend.
OPTIMAL = "optimal"  # solved to tolerance
INFEASIBLE = "infeasible"  # proven: no such force (a certificate comes with it)
UNBOUNDED = "unbounded"  # the objective or capacity has no finite optimum
NO_INTERIOR = "no_interior"  # feasible set has no strictly feasible point (MAXDET undefined)
MAX_ITERATIONS = "max_iterations"  # stopped before the tolerance was reached
NUMERICAL_ERROR = "numerical_error"  # non-finite values or a failed factorization
INACCURATE = "inaccurate"  # the backend reported a solution of reduced accuracy
SOLVER_ERROR = "solver_error"  # the backend raised


@dataclass(frozen=True, eq=False)
class ForceCheck:
    """Residuals of a contact wrench ``x`` against a grasp.

    equilibrium: ``||G x - F||`` [N, N m]; cone_margins: smallest eigenvalue of each ``P_i``
    (``>= 0`` inside); bound_slack: ``b - A x`` per bound row (``>= 0`` satisfied).
    """

    equilibrium: float
    cone_margins: np.ndarray
    bound_slack: np.ndarray
    bound_labels: tuple[str, ...]

    @property
    def min_cone_margin(self) -> float:
        return float(self.cone_margins.min())

    @property
    def min_bound_slack(self) -> float:
        return float(self.bound_slack.min()) if self.bound_slack.size else np.inf

    def ok(self, tol: float = 1e-7, scale: float = 1.0) -> bool:
        """True when every residual is within ``tol * scale``."""
        t = tol * scale
        return self.equilibrium <= t and self.min_cone_margin >= -t and self.min_bound_slack >= -t


def check_force(grasp: Grasp, x: np.ndarray, wrench: np.ndarray, bounds: Bounds) -> ForceCheck:
    """Recheck ``x`` from scratch: equilibrium, cones (closed-form eigenvalues), bounds."""
    x = np.asarray(x, dtype=float)
    eq = float(np.linalg.norm(grasp.G @ x - wrench))
    margins = np.array([cone_margin(c, xi) for c, xi in zip(grasp.contacts, grasp.split(x))])
    A, b, labels = bounds.inequalities(grasp.m)
    return ForceCheck(eq, margins, b - A @ x, tuple(labels))


@dataclass(frozen=True, eq=False)
class Certificate:
    """Proof that no contact wrench exists: multipliers ``y`` (6) and ``nu >= 0`` (bounds).

    Valid when ``s = A^T nu - G^T y`` lies in the dual cone ``K*`` and ``y.F - nu.b > 0``:
    then every ``x`` in the cones with ``A x <= b`` has ``0 <= s.x <= nu.b - y.F < 0``.
    """

    y: np.ndarray
    nu: np.ndarray

    def evidence(self, grasp: Grasp, wrench: np.ndarray, bounds: Bounds) -> dict[str, Any]:
        A, b, labels = bounds.inequalities(grasp.m)
        s = A.T @ self.nu - grasp.G.T @ self.y
        dual = [dual_cone_margin(c, si) for c, si in zip(grasp.contacts, grasp.split(s))]
        gap = float(self.y @ wrench - self.nu @ b)
        scale = float(np.linalg.norm(self.y) * max(1.0, np.linalg.norm(wrench)) + self.nu @ np.abs(b))
        return {"gap": gap, "dual_cone_margins": dual, "min_nu": float(self.nu.min(initial=0.0)), "scale": scale}

    def verify(self, grasp: Grasp, wrench: np.ndarray, bounds: Bounds, tol: float = 1e-9) -> bool:
        """Check the certificate independently of the solver that produced it."""
        e = self.evidence(grasp, wrench, bounds)
        norm_s = 1.0 + float(np.linalg.norm(self.y)) + float(np.abs(self.nu).sum())
        return e["min_nu"] >= 0.0 and e["gap"] > tol * e["scale"] and min(e["dual_cone_margins"]) >= -tol * norm_s

    def active_bounds(self, bounds: Bounds, m: int, top: int = 5) -> list[tuple[str, float]]:
        """The bound rows with the largest multipliers: the bounds that block the wrench."""
        _, _, labels = bounds.inequalities(m)
        order = np.argsort(-self.nu)[:top]
        return [(labels[i], float(self.nu[i])) for i in order if self.nu[i] > 0]


@dataclass(frozen=True, eq=False)
class _Result:
    status: str
    solver: str
    iterations: int
    solve_time: float  # [s]


@dataclass(frozen=True, eq=False)
class ForceClosureResult(_Result):
    problem: ForceClosureProblem
    has_force_closure: bool
    rank: int
    margin: float  # t* of docs/concepts.md, in the units of P (force)
    internal_force: np.ndarray | None  # x with G x = 0, sum of normals 1
    message: str = ""

    def check(self) -> ForceCheck | None:
        if self.internal_force is None:
            return None
        return check_force(self.problem.grasp, self.internal_force, np.zeros(6), Bounds())

    def to_json(self) -> dict[str, Any]:
        return {
            "has_force_closure": bool(self.has_force_closure),
            "margin": _num(self.margin),
            "internal_force": _list(self.internal_force),
            "status": self.status,
            "iterations": self.iterations,
        }


@dataclass(frozen=True, eq=False)
class ExistenceResult(_Result):
    problem: ExistenceProblem
    feasible: bool
    margin: float  # t* (<= 1); feasible iff >= 0
    force: np.ndarray | None
    certificate: Certificate | None = None
    message: str = ""

    def check(self) -> ForceCheck | None:
        if self.force is None:
            return None
        p = self.problem
        return check_force(p.grasp, self.force, p.wrench, p.bounds)

    def verify_certificate(self, tol: float = 1e-9) -> bool:
        p = self.problem
        return self.certificate is not None and self.certificate.verify(p.grasp, p.wrench, p.bounds, tol)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "feasible": bool(self.feasible),
            "margin": _num(self.margin),
            "force": _list(self.force),
            "status": self.status,
        }
        if self.certificate is not None:
            out["certificate"] = {"y": _list(self.certificate.y), "nu": _list(self.certificate.nu)}
        return out


@dataclass(frozen=True, eq=False)
class OptimizationResult(_Result):
    problem: OptimizationProblem
    objective: float
    force: np.ndarray | None
    history: np.ndarray | None = field(default=None, repr=False)  # normal forces per iteration
    message: str = ""

    @property
    def joint_torques(self) -> np.ndarray | None:
        if self.force is None:
            return None
        return self.problem.bounds.joint_torques(self.force)

    def check(self) -> ForceCheck | None:
        if self.force is None:
            return None
        p = self.problem
        return check_force(p.grasp, self.force, p.wrench, p.bounds)

    def to_json(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "objective": _num(self.objective),
            "force": _list(self.force),
            "joint_torques": _list(self.joint_torques),
            "iterations": self.iterations,
        }


@dataclass(frozen=True, eq=False)
class CapacityResult(_Result):
    problem: CapacityProblem
    capacity: float  # s* [units of the direction]; inf when unbounded
    force: np.ndarray | None  # x at s*
    message: str = ""

    def check(self) -> ForceCheck | None:
        if self.force is None or not np.isfinite(self.capacity):
            return None
        p = self.problem
        return check_force(p.grasp, self.force, p.base_wrench + self.capacity * p.direction, p.bounds)

    def to_json(self) -> dict[str, Any]:
        return {"status": self.status, "capacity": _num(self.capacity), "force": _list(self.force)}


def _num(value: float) -> float | str | None:
    if value is None:
        return None
    v = float(value)
    if np.isfinite(v):
        return v
    return "inf" if v > 0 else ("-inf" if v < 0 else None)


def _list(array: np.ndarray | None) -> list[float] | None:
    return None if array is None else [float(v) for v in np.asarray(array)]
