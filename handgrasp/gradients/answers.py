"""Derivatives of a hand grasp's answers with respect to its posture, per joint (docs/gradients.md).

The answers are those of ``handgrasp analyze``: the force-closure margin ``t*``, the existence
margin, the payload capacity [kg], the MAXDET optimal value and the optimal contact forces
``x*``. Each is differentiated at the posture of a :class:`~handgrasp.hand.hand_grasp.HandGrasp`
with the object fixed and the contacts recomputed as ``grasp_at_posture`` computes them
(:mod:`~handgrasp.gradients.matrix_derivatives`), by the sensitivity of the convex programs
(:mod:`~handgrasp.gradients.sensitivity`). An answer that is not differentiable there (or not
asked: no wrench, no gravity) carries a reason instead of numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.problems import Bounds, CapacityProblem, ExistenceProblem, ForceClosureProblem, OptimizationProblem
from ..core.results import OPTIMAL
from ..hand.hand_grasp import HandGrasp
from ..solvers import Solver, get_solver
from .matrix_derivatives import GraspDerivatives, grasp_derivatives
from .sensitivity import (
    DataDerivatives,
    Sensitivity,
    capacity_sensitivity,
    closure_sensitivity,
    existence_sensitivity,
    maxdet_sensitivity,
)

#: The differentiated answers, in the order of the JSON output.
ANSWERS = ("force_closure_margin", "existence_margin", "payload", "objective")


@dataclass(frozen=True, eq=False)
class AnswerGradient:
    """One answer and its derivative with respect to each joint.

    answer: one of :data:`ANSWERS`; value: the answer at the posture (margin [N], payload [kg],
    objective); joints: the joint names (model order); gradient: ``(n,)`` the derivative per
    joint [the answer's unit per rad, or per m for a prismatic joint], None when not
    differentiable; reason: why not ('' when it is); estimate: where the optimality system is
    singular, a candidate direction (the Lagrangian's derivative with least-squares multipliers at
    the backend's point; not a derivative), else None.
    """

    answer: str
    value: float
    joints: tuple[str, ...]
    gradient: np.ndarray | None
    reason: str = ""
    estimate: np.ndarray | None = None

    @property
    def differentiable(self) -> bool:
        return self.gradient is not None

    def as_dict(self) -> dict[str, float] | None:
        """Joint name -> derivative, or None when not differentiable."""
        if self.gradient is None:
            return None
        return {j: float(v) for j, v in zip(self.joints, self.gradient)}


@dataclass(frozen=True, eq=False)
class ForceGradient:
    """The MAXDET optimal contact wrench ``x*`` [N, N m] and ``dx*/dq`` ``(n, m)`` [per rad]
    (row ``k``: the derivative along joint ``k``), None with a reason when not differentiable."""

    force: np.ndarray | None
    joints: tuple[str, ...]
    gradient: np.ndarray | None
    reason: str = ""

    def as_dict(self) -> dict[str, list[float]] | None:
        if self.gradient is None:
            return None
        return {j: [float(v) for v in row] for j, row in zip(self.joints, self.gradient)}


@dataclass(frozen=True, eq=False)
class PostureGradients:
    """The derivatives of every answer of a hand grasp (:class:`AnswerGradient`, and the
    optimal forces' :class:`ForceGradient`), with the matrices' derivatives they came from."""

    force_closure_margin: AnswerGradient
    existence_margin: AnswerGradient
    payload: AnswerGradient
    objective: AnswerGradient
    force: ForceGradient
    derivatives: GraspDerivatives

    def answer(self, name: str) -> AnswerGradient:
        if name not in ANSWERS:
            from ..core.exceptions import InvalidInputError

            raise InvalidInputError("objective", name, f"must be one of {', '.join(ANSWERS)}")
        return getattr(self, name)

    def to_json(self) -> dict[str, Any]:
        """``{answer: {joint: derivative} or null, ..., "force": {joint: [dx*/dq_j]} or null,
        "reasons": {answer: why null}}`` (docs/json_output.md)."""
        out: dict[str, Any] = {name: getattr(self, name).as_dict() for name in ANSWERS}
        out["force"] = self.force.as_dict()
        reasons = {name: getattr(self, name).reason for name in ANSWERS if getattr(self, name).reason}
        if self.force.reason:
            reasons["force"] = self.force.reason
        out["reasons"] = reasons
        return out


def bound_derivatives(bounds: Bounds, m: int, derivatives: GraspDerivatives) -> DataDerivatives:
    """``dA``, ``db`` of the bound rows ``A x <= b`` (``Bounds.inequalities``): the effort rows
    move with ``J`` and ``g``, the contact-force box does not."""
    A, _, labels = bounds.inequalities(m)
    n = derivatives.grasp_map.shape[0]
    if derivatives.jacobian is None or derivatives.gravity_torques is None:
        if any(label.startswith("tau") for label in labels):
            raise ValueError("effort rows need grasp_derivatives(..., bounds=True)")
    dA = np.zeros((n, A.shape[0], m))
    db = np.zeros((n, A.shape[0]))
    for r, label in enumerate(labels):
        if not label.startswith("tau"):
            continue
        j = int(label.partition("[")[2].rstrip("]"))
        sign = 1.0 if label.startswith("tau_upper") else -1.0
        dA[:, r] = sign * derivatives.jacobian[:, :, j]
        db[:, r] = -sign * derivatives.gravity_torques[:, j]
    return DataDerivatives(derivatives.grasp_map, dA, db)


def _gradient(name: str, joints: tuple[str, ...], value: float, s: Sensitivity | str) -> AnswerGradient:
    if isinstance(s, str):
        return AnswerGradient(name, value, joints, None, s)
    value = s.value if s.gradient is not None else value
    return AnswerGradient(name, value, joints, s.gradient, s.reason, s.estimate)


def _closure(hg: HandGrasp, backend: Solver, data: DataDerivatives, joints: tuple[str, ...]) -> AnswerGradient:
    name = ANSWERS[0]
    r = backend.force_closure(ForceClosureProblem(hg.grasp))
    if r.internal_force is None or not np.isfinite(r.margin):
        return _gradient(name, joints, r.margin, "no internal force with a positive sum of normal components")
    if r.status != OPTIMAL:
        return _gradient(name, joints, r.margin, f"the force-closure margin was not solved ({r.status})")
    if r.rank < 6:
        return _gradient(name, joints, r.margin, f"rank(G) = {r.rank} < 6: the equilibrium rows are dependent")
    return _gradient(name, joints, r.margin, closure_sensitivity(hg.grasp, r.internal_force, r.margin, data))


def _existence(hg: HandGrasp, backend: Solver, data: DataDerivatives, joints: tuple[str, ...]) -> AnswerGradient:
    name = ANSWERS[1]
    if hg.wrench is None:
        return _gradient(name, joints, np.nan, "no wrench given")
    bounds = hg.bounds
    r = backend.existence(ExistenceProblem(hg.grasp, bounds, hg.wrench))
    if r.force is None:
        reason = f"no force to differentiate at ({r.status}: the wrench cannot be applied)"
        return _gradient(name, joints, r.margin, reason)
    if r.status != OPTIMAL:
        return _gradient(name, joints, r.margin, f"the existence margin was not solved ({r.status})")
    A, b, _ = bounds.inequalities(hg.grasp.m)
    return _gradient(name, joints, r.margin, existence_sensitivity(hg.grasp, hg.wrench, A, b, r.force, r.margin, data))


def _payload(hg: HandGrasp, backend: Solver, data: DataDerivatives, joints: tuple[str, ...]) -> AnswerGradient:
    name = ANSWERS[2]
    task = hg.payload_task()
    if task is None:
        return _gradient(name, joints, np.nan, "no gravity: no payload")
    bounds = hg.bounds
    r = backend.capacity(CapacityProblem(hg.grasp, bounds, task.direction, task.base))
    if r.status != OPTIMAL or r.force is None or not np.isfinite(r.capacity):
        return _gradient(name, joints, r.capacity, f"no finite payload to differentiate ({r.status})")
    A, b, _ = bounds.inequalities(hg.grasp.m)
    s = capacity_sensitivity(hg.grasp, task.direction, task.base, A, b, r.force, r.capacity, data)
    return _gradient(name, joints, r.capacity, s)


def _objective(
    hg: HandGrasp, backend: Solver, data: DataDerivatives, joints: tuple[str, ...]
) -> tuple[AnswerGradient, ForceGradient]:
    name = ANSWERS[3]
    if hg.wrench is None:
        reason = "no wrench given"
        return _gradient(name, joints, np.nan, reason), ForceGradient(None, joints, None, reason)
    bounds = hg.bounds
    problem = OptimizationProblem(hg.grasp, bounds, hg.wrench, hg.weights)
    r = backend.optimization(problem)
    if r.status != OPTIMAL or r.force is None:
        reason = f"no optimal forces to differentiate ({r.status})"
        return _gradient(name, joints, r.objective, reason), ForceGradient(None, joints, None, reason)
    A, b, _ = bounds.inequalities(hg.grasp.m)
    s = maxdet_sensitivity(hg.grasp, hg.wrench, problem.weight_vector, A, b, r.force, r.objective, data)
    force = ForceGradient(s.force if s.force is not None else r.force, joints, s.force_gradient, s.force_reason)
    return _gradient(name, joints, r.objective, s), force


def posture_gradients(hand_grasp: HandGrasp, solver: str | Solver = "auto", **options: Any) -> PostureGradients:
    """Every answer of ``hand_grasp`` and its derivative per joint (:class:`PostureGradients`);
    the answers are solved with ``solver`` (a backend name or object, with ``options``)."""
    backend = get_solver(solver, **options) if isinstance(solver, str) else solver
    derivatives = grasp_derivatives(hand_grasp)
    data = bound_derivatives(hand_grasp.bounds, hand_grasp.grasp.m, derivatives)
    joints = hand_grasp.joint_names
    objective, force = _objective(hand_grasp, backend, data, joints)
    return PostureGradients(
        _closure(hand_grasp, backend, data, joints),
        _existence(hand_grasp, backend, data, joints),
        _payload(hand_grasp, backend, data, joints),
        objective,
        force,
        derivatives,
    )


def _one(hand_grasp: HandGrasp, solver: str | Solver, options: dict[str, Any], bounds: bool = True):
    backend = get_solver(solver, **options) if isinstance(solver, str) else solver
    derivatives = grasp_derivatives(hand_grasp, bounds)
    if bounds:
        data = bound_derivatives(hand_grasp.bounds, hand_grasp.grasp.m, derivatives)
    else:  # force closure: no bound rows
        n, m = derivatives.grasp_map.shape[0], hand_grasp.grasp.m
        data = DataDerivatives(derivatives.grasp_map, np.zeros((n, 0, m)), np.zeros((n, 0)))
    return backend, data, hand_grasp.joint_names


def margin_gradient(hand_grasp: HandGrasp, solver: str | Solver = "auto", **options: Any) -> AnswerGradient:
    """The force-closure margin ``t*`` and ``dt*/dq`` per joint (only ``dG/dq`` is computed)."""
    return _closure(hand_grasp, *_one(hand_grasp, solver, options, bounds=False))


def existence_gradient(hand_grasp: HandGrasp, solver: str | Solver = "auto", **options: Any) -> AnswerGradient:
    """The existence margin of the task wrench and its derivative per joint."""
    return _existence(hand_grasp, *_one(hand_grasp, solver, options))


def payload_gradient(hand_grasp: HandGrasp, solver: str | Solver = "auto", **options: Any) -> AnswerGradient:
    """The payload capacity [kg] along gravity and its derivative per joint [kg/rad]."""
    return _payload(hand_grasp, *_one(hand_grasp, solver, options))


def objective_gradient(hand_grasp: HandGrasp, solver: str | Solver = "auto", **options: Any) -> AnswerGradient:
    """The MAXDET optimal value ``w.x* - ln det P(x*)`` and its derivative per joint."""
    return _objective(hand_grasp, *_one(hand_grasp, solver, options))[0]


def force_gradient(hand_grasp: HandGrasp, solver: str | Solver = "auto", **options: Any) -> ForceGradient:
    """The MAXDET optimal forces ``x*`` and ``dx*/dq`` ``(n, m)``."""
    return _objective(hand_grasp, *_one(hand_grasp, solver, options))[1]


def format_gradients(gradients: PostureGradients, top: int = 4) -> str:
    """The derivatives as lines of text: per answer its value, the joints with the largest
    derivatives, or the reason it has none."""
    lines = ["  derivatives per joint [per rad]:"]
    for name in ANSWERS:
        a = gradients.answer(name)
        if a.gradient is None:
            lines.append(f"    {name:22s} -- {a.reason}")
            continue
        order = np.argsort(-np.abs(a.gradient))[:top]
        cells = ", ".join(f"{a.joints[j]} {a.gradient[j]:+.4g}" for j in order)
        lines.append(f"    {name:22s} {a.value:.6g}; largest: {cells}")
    return "\n".join(lines)
