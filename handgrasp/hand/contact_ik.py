"""Contact IK: move chosen fingers from a rough posture until their fingertips touch the object.

For each chosen finger ``i`` with fingertip sphere (centre ``c_i(q)``, radius ``r_i``) the task
is the gap ``e_i(q) = d(c_i(q)) - r_i = 0``, with ``d`` the object's signed distance. Its
gradient is ``n_i^T J_ci(q)`` (``n_i`` the outward surface normal at the closest point,
``J_ci`` the translational Jacobian of the sphere centre). Each iteration takes the damped
least-squares step

    dq = -A^T (A A^T + lambda^2 I)^{-1} e,    A = [n_i^T J_ci] (k x n, only the chosen fingers' joints)

limited to ``max_step`` [rad] per joint, halved until the gaps decrease, and projected onto the
joint limits; joints at a limit that the step pushes further are frozen for that step. A
finger whose gap stays above ``tolerance`` (out of reach, or blocked by its limits) is
reported in :attr:`ContactIKResult.unreached`; the others are still brought into contact.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..core.exceptions import InvalidInputError
from .model import Hand, HandPosture
from .objects import GraspObject


@dataclass(frozen=True, eq=False)
class ContactIKResult:
    """The outcome of :func:`solve_contact_ik`.

    posture: the final posture (within the joint limits); fingers: the fingers moved;
    gaps: finger -> final gap [m]; reached / unreached: fingers within / beyond ``tolerance``;
    iterations: steps taken; initial_gaps: finger -> gap at the start [m].
    """

    posture: HandPosture
    fingers: tuple[str, ...]
    gaps: Mapping[str, float]
    reached: tuple[str, ...]
    unreached: tuple[str, ...]
    iterations: int
    tolerance: float
    initial_gaps: Mapping[str, float]

    @property
    def success(self) -> bool:
        """True when every chosen finger touches the object (``|gap| <= tolerance``)."""
        return not self.unreached

    def message(self) -> str:
        if self.success:
            return f"all fingers in contact after {self.iterations} iterations"
        parts = [f"{f} (gap {self.gaps[f]:.4g} m)" for f in self.unreached]
        return "fingers that could not reach the object: " + ", ".join(parts)


def _gaps_and_gradients(
    posture: HandPosture, obj: GraspObject, fingers: Sequence[str], with_gradients: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    hand = posture.hand
    e = np.zeros(len(fingers))
    A = np.zeros((len(fingers), hand.n)) if with_gradients else None
    for i, finger in enumerate(fingers):
        tip = hand.fingertip(finger)
        c = posture.fingertip_center(finger)
        s = obj.closest_surface(c)
        e[i] = s.distance - tip.radius
        if A is not None:
            A[i] = s.normal @ posture.point_jacobian(tip.frame, c)[:3]
    return e, A


def solve_contact_ik(
    hand: Hand,
    posture: object,
    obj: GraspObject,
    fingers: Sequence[str] | None = None,
    *,
    tolerance: float = 1e-6,
    max_iterations: int = 200,
    damping: float = 1e-3,
    max_step: float = 0.2,
    check_limits: bool = True,
) -> ContactIKResult:
    """Bring the fingertips of ``fingers`` (default: all) onto the surface of ``obj``.

    posture: the rough starting posture (mapping by joint name, vector in model order, or a
    :class:`HandPosture`); tolerance: target ``|gap|`` [m]; damping: ``lambda`` [m];
    max_step: largest joint change per iteration [rad]. Only the joints that move the chosen
    fingers change. Fingers that cannot reach are reported, not raised.
    """
    fingers = tuple(hand.fingers if fingers is None else fingers)
    if not fingers:
        raise InvalidInputError("ik.fingers", [], "choose at least one finger")
    for i, f in enumerate(fingers):
        hand.fingertip(f, f"ik.fingers[{i}]")
    fingers = tuple(hand.fingertip(f).finger for f in fingers)
    if len(set(fingers)) != len(fingers):
        raise InvalidInputError("ik.fingers", list(fingers), "a finger is listed twice")
    if tolerance <= 0 or max_iterations < 0 or damping < 0 or max_step <= 0:
        raise InvalidInputError(
            "ik",
            {"tolerance": tolerance, "max_iterations": max_iterations, "damping": damping, "max_step": max_step},
            "tolerance and max_step must be > 0, damping and max_iterations >= 0",
        )
    start = posture if isinstance(posture, HandPosture) and posture.hand is hand else hand.at(posture, check_limits)
    values = hand.clip(start.values.copy())
    movable = np.zeros(hand.n, dtype=bool)
    for f in fingers:
        for j in hand.finger_joints(f):
            movable[hand.joint_index(j)] = True
    lower, upper = hand.lower_limits, hand.upper_limits

    current = hand.at(values, check_limits=False)
    e, A = _gaps_and_gradients(current, obj, fingers)
    initial = dict(zip(fingers, e.tolist()))
    iterations = 0
    while iterations < max_iterations:
        if np.all(np.abs(e) <= tolerance):
            break
        assert A is not None
        free = movable.copy()
        dq = np.zeros(hand.n)
        for _ in range(hand.n + 1):  # drop joints pushed against their limits, then re-solve
            Aa = A[:, free]
            dq = np.zeros(hand.n)
            dq[free] = -Aa.T @ np.linalg.solve(Aa @ Aa.T + damping**2 * np.eye(Aa.shape[0]), e)
            blocked = free & (((values <= lower + 1e-12) & (dq < 0)) | ((values >= upper - 1e-12) & (dq > 0)))
            if not np.any(blocked):
                break
            free &= ~blocked
            if not np.any(free):
                dq[:] = 0.0
                break
        biggest = float(np.max(np.abs(dq)))
        if biggest == 0.0:
            break  # every finger still out of contact is stuck at its limits
        if biggest > max_step:
            dq *= max_step / biggest
        merit = float(np.sum(e**2))
        step, accepted = 1.0, False
        while step > 1e-6:
            trial_values = np.clip(values + step * dq, lower, upper)
            trial = hand.at(trial_values, check_limits=False)
            e_trial, _ = _gaps_and_gradients(trial, obj, fingers, with_gradients=False)
            if float(np.sum(e_trial**2)) < merit:
                accepted = True
                break
            step /= 2
        if not accepted:
            break  # no descent: a local minimum of the gap (out of reach)
        iterations += 1
        values = trial_values
        current = trial
        e, A = _gaps_and_gradients(current, obj, fingers)
    gaps = dict(zip(fingers, e.tolist()))
    reached = tuple(f for f in fingers if abs(gaps[f]) <= tolerance)
    unreached = tuple(f for f in fingers if abs(gaps[f]) > tolerance)
    return ContactIKResult(current, fingers, gaps, reached, unreached, iterations, tolerance, initial)
