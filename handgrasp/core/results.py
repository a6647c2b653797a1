"""Results of the grasp problems: frozen dataclasses that can recheck themselves.

Every result keeps the problem it answers, so ``result.check()`` recomputes
``G x = F``, every cone and every bound from the problem data alone, independently of the
solver that produced it. Results are built with keywords only, and every result names the
backend that answered it (``solver``: ``"native"``, ``"cvxpy"``, ``"clarabel"``, ``"linearized"``), which the
JSON of ``to_json`` repeats, so that an answer of the ``auto`` fallback can be told apart.

Values that no finite number describes, the same in every backend: a margin or capacity of an
infeasible problem is ``-inf`` (the value of an infeasible maximization), the objective of an
infeasible optimization ``+inf`` (of an infeasible minimization), an unbounded capacity ``+inf``
and an unbounded objective ``-inf``; ``nan`` where the backend could not decide (no interior,
iteration limit without a point, error). In JSON (``to_json``) a non-finite number is written
as the string ``"inf"`` or ``"-inf"``, and ``nan`` as ``null``.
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
INFEASIBLE = "infeasible"  # proven: no such force (a verified certificate, or a rank argument)
UNBOUNDED = "unbounded"  # the objective or capacity has no finite optimum
NO_INTERIOR = "no_interior"  # feasible set has no strictly feasible point (MAXDET undefined)
MAX_ITERATIONS = "max_iterations"  # stopped before the tolerance was reached
NUMERICAL_ERROR = "numerical_error"  # non-finite values or a failed factorization
INACCURATE = "inaccurate"  # the backend reported a solution of reduced accuracy
SOLVER_ERROR = "solver_error"  # the backend raised
UNVERIFIED = "unverified"  # the backend found no force, but its proof (certificate) did not verify

#: Statuses that answer the question asked; every other one is undecided (the CLI exits 3).
ANSWERED = frozenset({OPTIMAL, INFEASIBLE, UNBOUNDED})


#: Relative tolerance of a verified certificate (:meth:`Certificate.verify`): what "verified" means
#: everywhere, the native backend's "infeasible" included.
VERIFY_TOL = 1e-9


@dataclass(frozen=True, eq=False, kw_only=True)
class ForceCheck:
    """Residuals of a contact wrench ``x`` against a grasp.

    equilibrium: ``||G x - F||`` [N and N m mixed, as the rows of ``G``]; cone_margins: smallest
    eigenvalue of each ``P_i`` [N] (``>= 0`` inside); bound_slack: ``b - A x`` per bound row [the
    row's unit: N for force rows, N m for torque rows] (``>= 0`` satisfied); bound_labels: the
    name of each bound row.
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
    return ForceCheck(equilibrium=eq, cone_margins=margins, bound_slack=b - A @ x, bound_labels=tuple(labels))


@dataclass(frozen=True, eq=False, kw_only=True)
class Certificate:
    """Proof that no contact wrench exists: multipliers ``y`` (6) and ``nu >= 0`` (bounds).

    y: multipliers of the rows of ``G x = F`` [per unit of each row: 1/N, 1/(N m)]; nu:
    multipliers of the bound rows ``A x <= b`` (one per row, ``>= 0``, per unit of the row); a
    backend returns them normalized, ``|(y, nu)| = 1``. Valid when ``s = A^T nu - G^T y`` lies in
    the dual cone ``K*`` and ``y.F - nu.b > 0``:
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

    def verify(self, grasp: Grasp, wrench: np.ndarray, bounds: Bounds, tol: float = VERIFY_TOL) -> bool:
        """Check the certificate independently of the solver that produced it: ``nu >= 0``, the
        gap ``y.F - nu.b > tol * scale`` and every dual cone margin ``>= -tol * (1 + |y| + |nu|_1)``."""
        e = self.evidence(grasp, wrench, bounds)
        norm_s = 1.0 + float(np.linalg.norm(self.y)) + float(np.abs(self.nu).sum())
        return e["min_nu"] >= 0.0 and e["gap"] > tol * e["scale"] and min(e["dual_cone_margins"]) >= -tol * norm_s

    def active_bounds(self, bounds: Bounds, m: int, top: int = 5) -> list[tuple[str, float]]:
        """The bound rows with the largest multipliers: the bounds that block the wrench."""
        _, _, labels = bounds.inequalities(m)
        order = np.argsort(-self.nu)[:top]
        return [(labels[i], float(self.nu[i])) for i in order if self.nu[i] > 0]


@dataclass(frozen=True, eq=False, kw_only=True)
class _Result:
    """Fields of every result: status: a status word above; solver: the backend that answered
    (``"native"``, ``"cvxpy"``, ``"clarabel"``, ``"linearized"``); iterations: the backend's iterations (Newton
    steps, interior-point iterations) [count]; solve_time: wall-clock time of the solve [s]."""

    status: str
    solver: str
    iterations: int
    solve_time: float  # [s]

    @property
    def answered(self) -> bool:
        """True when the status answers the question (optimal, infeasible, unbounded)."""
        return self.status in ANSWERED

    @classmethod
    def of_fields(cls, **fields: Any):
        """The result of every field given (none left to its default), stored as they are: what
        a batch builds per problem, where the generated ``__init__`` of a frozen dataclass (one
        ``object.__setattr__`` per field) costs about 1.2 us of a 30 us problem."""
        if len(fields) != len(cls.__dataclass_fields__):
            missing = sorted(set(cls.__dataclass_fields__) - set(fields))
            raise TypeError(f"{cls.__name__}.of_fields needs every field: {missing or sorted(fields)}")
        result = object.__new__(cls)
        result.__dict__.update(fields)
        return result


@dataclass(frozen=True, eq=False, kw_only=True)
class ForceClosureResult(_Result):
    """Force closure of a grasp (plus the fields of every result: status, solver, iterations
    [count], solve_time [s]).

    problem: the problem answered; has_force_closure: the verdict; rank: ``rank(G)`` [count];
    margin: ``t*`` of docs/concepts.md [N: the units of ``P``, per unit sum of normal forces]
    (``-inf`` when no internal force has a positive sum of normal components); internal_force:
    ``x`` with ``G x = 0`` and normal components summing to 1 [N, N m for torsion] or None;
    message: what the backend had to say.
    """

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
            "solver": self.solver,
            "iterations": self.iterations,
        }


@dataclass(frozen=True, eq=False, kw_only=True)
class ExistenceResult(_Result):
    """Can the contacts apply the wrench (plus the fields of every result)?

    problem: the problem answered; feasible: the verdict; margin: ``t*`` [N, capped at the
    problem's force scale; ``min(t, 1)``], feasible iff ``>= 0`` (``-inf`` for a wrench outside
    range(G)); force: a contact wrench ``x`` [N, N m for torsion] when feasible, else None;
    certificate: the proof of a "no" (``infeasible`` comes with one that verifies); message: notes.
    """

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

    def verify_certificate(self, tol: float = VERIFY_TOL) -> bool:
        p = self.problem
        return self.certificate is not None and self.certificate.verify(p.grasp, p.wrench, p.bounds, tol)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "feasible": bool(self.feasible),
            "margin": _num(self.margin),
            "force": _list(self.force),
            "status": self.status,
            "solver": self.solver,
        }
        if self.certificate is not None:
            out["certificate"] = {"y": _list(self.certificate.y), "nu": _list(self.certificate.nu)}
        return out


@dataclass(frozen=True, eq=False, kw_only=True)
class OptimizationResult(_Result):
    """The optimal contact wrench (plus the fields of every result).

    problem: the problem answered; objective: ``w.x - ln det P(x)`` (maxdet) or ``w.x`` (linear)
    [the weights' units times N; ``ln det P`` of ``P`` in N], ``+inf`` when infeasible, ``-inf``
    when unbounded, ``nan`` when undecided (JSON: ``"inf"``, ``"-inf"``, ``null``); force: ``x``
    [N, N m for torsion] or None; history: the normal forces [N] after each iteration (when
    recorded) or None; message: notes.
    """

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
            "solver": self.solver,
        }


@dataclass(frozen=True, eq=False, kw_only=True)
class CapacityResult(_Result):
    """The wrench capacity along a direction (plus the fields of every result).

    problem: the problem answered; capacity: ``s*`` [dimensionless: ``s d`` is a wrench in the
    direction's N, N m], ``-inf`` when infeasible for every ``s``, ``+inf`` when unbounded, ``nan``
    when undecided; force: ``x`` at ``s*`` [N, N m for torsion] or None; message: notes.
    """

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
        return {
            "status": self.status,
            "capacity": _num(self.capacity),
            "force": _list(self.force),
            "solver": self.solver,
        }


def _num(value: float) -> float | str | None:
    if value is None:
        return None
    v = float(value)
    if np.isfinite(v):
        return v
    return "inf" if v > 0 else ("-inf" if v < 0 else None)


def _list(array: np.ndarray | None) -> list[float] | None:
    return None if array is None else [float(v) for v in np.asarray(array)]
