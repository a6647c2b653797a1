"""``handgrasp improve``: climb an answer of a hand grasp over the postures that keep its contacts.

From the document's posture, each iteration takes the answer's derivative per joint
(:func:`~handgrasp.gradients.answers.posture_gradients`), projects it onto the tangent space of
the contact constraints (the fingertip gaps' gradients, and the clearances of links at the
collision margin, held), with the joints at a limit that it pushes further frozen (where the
optimality system is singular, the multipliers' least-squares candidate stands in for the
derivative, :attr:`~handgrasp.gradients.answers.AnswerGradient.estimate`), steps along
it, and re-projects onto the object with the contact IK (``solve_contact_ik`` with the
collision margin, no restarts). A step is kept when the answer grew and no pair of links (or
a link and the object) overlaps that did not at the posture before; else it is halved. The
climb stops at a stationary point (the projected derivative below ``stationarity`` times the
derivative), when a step no longer helps after ``halvings`` halvings, or after
``max_iterations``.

Scores: ``force_closure_margin`` and ``payload`` are raised, ``objective`` (MAXDET's
``w.x - ln det P``, smaller is better) is lowered. Evaluations: each trial posture (its
contact IK and, when that succeeds, the answer there) counts one, each derivative one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.exceptions import InvalidInputError
from ..core.problems import CapacityProblem, ForceClosureProblem, OptimizationProblem
from ..core.results import OPTIMAL
from ..hand.collisions import collision_model
from ..hand.contact_ik import RECOMMENDED_COLLISION_MARGIN, solve_contact_ik
from ..hand.hand_grasp import HandGrasp
from ..hand.model import HandPosture
from ..solvers import Solver, get_solver
from .answers import margin_gradient, objective_gradient, payload_gradient

#: The answers ``improve`` can climb, and the sign that makes "larger is better".
OBJECTIVES = {"force_closure_margin": 1.0, "payload": 1.0, "objective": -1.0}
_GRADIENTS = {
    "force_closure_margin": margin_gradient,
    "payload": payload_gradient,
    "objective": objective_gradient,
}
#: First and largest joint step [rad] (the largest change of a joint in one iteration).
FIRST_STEP = 0.05
MAX_STEP = 0.2
#: Smallest joint step tried [rad] before the climb gives up.
MIN_STEP = 1e-5


@dataclass(frozen=True, eq=False)
class ImproveStep:
    """One kept step: iteration, the answer after it, the joint step [rad], evaluations so far,
    the posture reached (joint values in model order)."""

    iteration: int
    score: float
    step: float
    evaluations: int
    values: np.ndarray


@dataclass(frozen=True, eq=False)
class ImproveResult:
    """The outcome of :func:`improve_grasp`.

    objective: the answer climbed; before, after: its value at the start and at the end;
    initial, final: the grasps; evaluations: trial postures plus derivatives taken [count];
    iterations: steps kept; stop: why the climb ended; history: the kept steps.
    """

    objective: str
    before: float
    after: float
    initial: HandGrasp
    final: HandGrasp
    evaluations: int
    iterations: int
    stop: str
    history: tuple[ImproveStep, ...]

    @property
    def gain(self) -> float:
        """Relative improvement ``(after - before) / |before|``, positive when better (for
        ``objective``: when lower)."""
        change = OBJECTIVES[self.objective] * (self.after - self.before)
        return change / abs(self.before) if self.before else (np.inf if change > 0 else 0.0)


def answer_value(hand_grasp: HandGrasp, objective: str, backend: Solver) -> float:
    """The answer ``objective`` at a grasp (``-inf``/``+inf`` when it has none, so that a
    climb never accepts such a posture)."""
    if objective == "force_closure_margin":
        r = backend.force_closure(ForceClosureProblem(hand_grasp.grasp))
        return float(r.margin) if r.status == OPTIMAL else -np.inf
    if objective == "payload":
        task = hand_grasp.payload_task()
        if task is None:
            raise InvalidInputError("objective", objective, "a payload needs gravity")
        r = backend.capacity(CapacityProblem(hand_grasp.grasp, hand_grasp.bounds, task.direction, task.base))
        return float(r.capacity) if r.status == OPTIMAL else -np.inf
    if hand_grasp.wrench is None:
        raise InvalidInputError("objective", objective, "the MAXDET objective needs a task wrench")
    r = backend.optimization(
        OptimizationProblem(hand_grasp.grasp, hand_grasp.bounds, hand_grasp.wrench, hand_grasp.weights)
    )
    return float(r.objective) if r.status == OPTIMAL else np.inf


def _tangent_projection(rows: np.ndarray, free: np.ndarray, g: np.ndarray) -> np.ndarray:
    """``g`` projected onto ``{d: rows d = 0, d_j = 0 off free}`` (least squares)."""
    d = np.where(free, g, 0.0)
    A = rows[:, free]
    if A.size:
        U, sv, _ = np.linalg.svd(A.T, full_matrices=False)
        Q = U[:, sv > 1e-10 * max(sv.max(initial=0.0), 1e-300)]
        df = d[free] - Q @ (Q.T @ d[free])
        d = np.zeros_like(d)
        d[free] = df
    return d


def _pairs(hand_grasp: HandGrasp) -> frozenset[tuple[str, str]]:
    """The pairs of the hand's links (and links with the object) that overlap at a grasp."""
    return frozenset((p.link, p.other) for p in hand_grasp.collisions().penetrations)


def _gap_rows(posture: HandPosture, hand_grasp: HandGrasp) -> np.ndarray:
    """Gradients of the fingertip gaps ``n_out . J_c`` (one row per contact)."""
    rows = []
    for lc in hand_grasp.located:
        s = hand_grasp.object.closest_surface(lc.sphere_center)
        tip = posture.hand.fingertip(lc.finger)
        rows.append(s.normal @ posture.point_jacobian(tip.frame, np.asarray(lc.sphere_center))[:3])
    return np.array(rows)


def improve_grasp(
    start: HandGrasp,
    at: Callable[[HandPosture], HandGrasp],
    objective: str = "force_closure_margin",
    *,
    solver: str | Solver = "auto",
    collision_margin: float | None = RECOMMENDED_COLLISION_MARGIN,
    max_iterations: int = 200,
    stationarity: float = 1e-6,
    halvings: int = 8,
    ik_tolerance: float = 1e-7,
    max_evaluations: int | None = None,
    **options: Any,
) -> ImproveResult:
    """Climb ``objective`` (:data:`OBJECTIVES`) from ``start``; ``at(posture)`` builds the grasp at
    another posture (as the document does, e.g. :meth:`~handgrasp.files.hand_document.DocumentGrasps.at`).

    collision_margin [m]: kept by every other link from the object through the re-projection
    (None: not looked at); stationarity: stop when the projected derivative is below this
    times the derivative (both max-norms); halvings: step halvings tried before stopping;
    ik_tolerance: the re-projection's gap tolerance [m]; max_evaluations: stop when this many
    evaluations are spent (None: no limit).
    """
    if objective not in OBJECTIVES:
        raise InvalidInputError("objective", objective, f"must be one of {', '.join(OBJECTIVES)}")
    sign = OBJECTIVES[objective]
    backend = get_solver(solver, **options) if isinstance(solver, str) else solver
    hand = start.posture.hand
    fingers = list(start.fingers)
    model = collision_model(hand)
    lower, upper = hand.lower_limits, hand.upper_limits
    current = start
    pairs = _pairs(current)
    score = answer_value(current, objective, backend)
    evaluations = 1
    before = score
    history: list[ImproveStep] = []
    step = FIRST_STEP
    stop = f"{max_iterations} iterations"
    budget = np.inf if max_evaluations is None else max_evaluations
    differentiate = _GRADIENTS[objective]
    for iteration in range(1, max_iterations + 1):
        if evaluations >= budget:
            stop = f"{max_evaluations} evaluations"
            break
        answer = differentiate(current, backend)
        evaluations += 1
        derivative = answer.gradient if answer.gradient is not None else answer.estimate
        if derivative is None:
            stop = f"not differentiable here: {answer.reason}"
            break
        g = sign * derivative
        q = current.posture.values
        rows = [_gap_rows(current.posture, current)]
        if collision_margin is not None:
            clear = model.object_clearances(
                current.posture, current.object, exclude_fingers=fingers, within=collision_margin + 1e-4
            )
            if clear.gradients.size:
                rows.append(clear.gradients)
        A = np.vstack(rows)
        free = np.ones(hand.n, dtype=bool)
        for _ in range(hand.n):
            d = _tangent_projection(A, free, g)
            pushing = free & (((q >= upper - 1e-9) & (d > 0)) | ((q <= lower + 1e-9) & (d < 0)))
            if not pushing.any():
                break
            free &= ~pushing
        if np.abs(d).max() <= stationarity * np.abs(g).max():
            stop = "stationary: the projected derivative vanishes"
            break
        direction = d / np.abs(d).max()
        accepted = False
        for _ in range(halvings + 1):
            if evaluations >= budget:
                break
            trial = np.clip(q + step * direction, lower, upper)
            ik = solve_contact_ik(
                hand,
                trial,
                current.object,
                fingers,
                tolerance=ik_tolerance,
                collision_margin=collision_margin,
                restarts=0,
            )
            evaluations += 1
            if ik.success:
                try:
                    candidate = at(ik.posture)
                except InvalidInputError:
                    candidate = None
                if candidate is not None:
                    value = answer_value(candidate, objective, backend)
                    if sign * (value - score) > 0 and _pairs(candidate) <= pairs:
                        accepted = True
                        break
            step *= 0.5
            if step < MIN_STEP:
                break
        if not accepted:
            stop = f"{max_evaluations} evaluations" if evaluations >= budget else "no step helps any more"
            break
        current, score, pairs = candidate, value, _pairs(candidate)
        history.append(ImproveStep(iteration, score, float(step), evaluations, current.posture.values))
        step = min(2.0 * step, MAX_STEP)
    return ImproveResult(objective, before, score, start, current, evaluations, len(history), stop, tuple(history))
