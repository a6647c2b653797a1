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

One iteration (:func:`_descend`) serves two entries: :func:`solve_contact_ik` on a hand and a
posture (each trial posture a :class:`HandPosture`, the object queried point by point), and
:func:`contact_ik` on a :class:`~handgrasp.hand.kinematics.HandKinematics` (one reused
Pinocchio ``Data``, the fingertips queried together), which the sweeps run sample after
sample. Both take two options: ``stall_window`` (give up when the sum of squared gaps has
shrunk by less than ``stall_ratio`` over that many iterations: a finger out of reach creeps
along its limits for hundreds of tiny steps, one that reaches converges quadratically; off by
default in :func:`solve_contact_ik`) and, in :func:`contact_ik`, a warm start (the moving
joints taken from another posture, retried from the given one when that fails).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..core.exceptions import InvalidInputError
from .kinematics import FingerSet, HandKinematics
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


class _PostureGaps:
    """The gaps at a posture of ``hand`` (a :class:`HandPosture` per evaluation)."""

    def __init__(self, hand: Hand, obj: GraspObject, fingers: Sequence[str]) -> None:
        self.hand, self.obj, self.fingers = hand, obj, fingers
        self.posture: HandPosture | None = None

    def __call__(self, values: np.ndarray, gradients: bool) -> tuple[np.ndarray, np.ndarray | None]:
        self.posture = self.hand.at(values, check_limits=False)
        return _gaps_and_gradients(self.posture, self.obj, self.fingers, gradients)

    @staticmethod
    def merit(e: np.ndarray) -> float:
        return float(np.sum(e**2))


class _KinematicGaps:
    """The gaps ``e = d(c) - r`` (k,) and their gradients ``n^T J_c`` (k, n) on reused kinematics."""

    def __init__(self, kinematics: HandKinematics, tips: FingerSet, obj: GraspObject) -> None:
        self.kinematics, self.tips, self.obj = kinematics, tips, obj

    def __call__(self, values: np.ndarray, gradients: bool) -> tuple[np.ndarray, np.ndarray | None]:
        kin, tips = self.kinematics, self.tips
        kin.update(values, jacobians=gradients)
        c = kin.centers(tips)
        if not gradients:
            return self.obj.signed_distances(c) - tips.radii, None
        d, _, n = self.obj.closest_surfaces(c)
        return d - tips.radii, np.einsum("ka,kan->kn", n, kin.center_jacobians(tips, c))

    @staticmethod
    def merit(e: np.ndarray) -> float:
        return float(e @ e)


def _descend(
    gaps: _PostureGaps | _KinematicGaps,
    values: np.ndarray,
    movable: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    tolerance: float,
    max_iterations: int,
    damping: float,
    max_step: float,
    stall_window: int | None,
    stall_ratio: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The damped least-squares iteration of the module docstring from ``values`` (within the
    limits), moving the joints ``movable`` (indices) only. Returns the final values, the final
    and initial gaps, and the iterations taken. The gradients are not evaluated at the final
    posture when the step that reached it already lands within ``tolerance``."""
    idx = movable
    lo, hi = lower[idx], upper[idx]
    e, A = gaps(values, True)
    initial = e
    iterations = 0
    merit = gaps.merit(e)
    merits = [merit]
    reg = damping**2 * np.eye(e.size)
    while iterations < max_iterations:
        if float(np.max(np.abs(e))) <= tolerance:
            break
        if stall_window is not None and iterations >= stall_window:
            if merit > (1.0 - stall_ratio) * merits[-1 - stall_window]:
                break
        assert A is not None
        q = values[idx]
        Am = A[:, idx]
        at_lower = q <= lo + 1e-12
        at_upper = q >= hi - 1e-12
        dq = -Am.T @ np.linalg.solve(Am @ Am.T + reg, e)
        if at_lower.any() or at_upper.any():  # drop joints pushed against their limits, then re-solve
            free = np.ones(idx.size, dtype=bool)
            for _ in range(idx.size + 1):
                blocked = free & ((at_lower & (dq < 0)) | (at_upper & (dq > 0)))
                if not blocked.any():
                    break
                free &= ~blocked
                dq = np.zeros(idx.size)
                if not free.any():
                    break
                Aa = Am[:, free]
                dq[free] = -Aa.T @ np.linalg.solve(Aa @ Aa.T + reg, e)
        biggest = float(np.max(np.abs(dq))) if dq.size else 0.0
        if biggest == 0.0:
            break  # every finger still out of contact is stuck at its limits
        if biggest > max_step:
            dq *= max_step / biggest
        step, accepted = 1.0, False
        trial = values
        while step > 1e-6:
            trial = values.copy()
            trial[idx] = np.minimum(np.maximum(q + step * dq, lo), hi)
            e_trial, _ = gaps(trial, False)
            if gaps.merit(e_trial) < merit:
                accepted = True
                break
            step /= 2
        if not accepted:
            break  # no descent: a local minimum of the gap (out of reach)
        iterations += 1
        values = trial
        if float(np.max(np.abs(e_trial))) <= tolerance:  # done: the gradients are not needed
            e = e_trial
            break
        e, A = gaps(values, True)
        merit = gaps.merit(e)
        merits.append(merit)
    return values, e, initial, iterations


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
    stall_window: int | None = None,
    stall_ratio: float = 0.05,
) -> ContactIKResult:
    """Bring the fingertips of ``fingers`` (default: all) onto the surface of ``obj``.

    posture: the rough starting posture (mapping by joint name, vector in model order, or a
    :class:`HandPosture`); tolerance: target ``|gap|`` [m]; damping: ``lambda`` [m];
    max_step: largest joint change per iteration [rad]; stall_window, stall_ratio: stop when
    the sum of squared gaps shrank by less than ``stall_ratio`` over the last ``stall_window``
    iterations (None: never). Only the joints that move the chosen fingers change. Fingers
    that cannot reach are reported, not raised.
    """
    fingers = tuple(hand.fingers if fingers is None else fingers)
    if not fingers:
        raise InvalidInputError("ik.fingers", [], "choose at least one finger")
    for i, f in enumerate(fingers):
        hand.fingertip(f, f"ik.fingers[{i}]")
    fingers = tuple(hand.fingertip(f).finger for f in fingers)
    if len(set(fingers)) != len(fingers):
        raise InvalidInputError("ik.fingers", list(fingers), "a finger is listed twice")
    _check_options(tolerance, max_iterations, damping, max_step, stall_window, stall_ratio)
    start = posture if isinstance(posture, HandPosture) and posture.hand is hand else hand.at(posture, check_limits)
    values = hand.clip(start.values.copy())
    movable = np.zeros(hand.n, dtype=bool)
    for f in fingers:
        for j in hand.finger_joints(f):
            movable[hand.joint_index(j)] = True
    gaps = _PostureGaps(hand, obj, fingers)
    values, e, e0, iterations = _descend(
        gaps,
        values,
        np.flatnonzero(movable),
        hand.lower_limits,
        hand.upper_limits,
        tolerance,
        max_iterations,
        damping,
        max_step,
        stall_window,
        stall_ratio,
    )
    current = gaps.posture
    if current is None or not np.array_equal(current.values, values):
        current = hand.at(values, check_limits=False)
    initial = dict(zip(fingers, e0.tolist()))
    gaps_out = dict(zip(fingers, e.tolist()))
    reached = tuple(f for f in fingers if abs(gaps_out[f]) <= tolerance)
    unreached = tuple(f for f in fingers if abs(gaps_out[f]) > tolerance)
    return ContactIKResult(current, fingers, gaps_out, reached, unreached, iterations, tolerance, initial)


def _check_options(
    tolerance: float, max_iterations: int, damping: float, max_step: float, stall_window: int | None, stall_ratio: float
) -> None:
    if tolerance <= 0 or max_iterations < 0 or damping < 0 or max_step <= 0:
        raise InvalidInputError(
            "ik",
            {"tolerance": tolerance, "max_iterations": max_iterations, "damping": damping, "max_step": max_step},
            "tolerance and max_step must be > 0, damping and max_iterations >= 0",
        )
    if stall_window is not None and (stall_window < 1 or not 0.0 <= stall_ratio < 1.0):
        raise InvalidInputError(
            "ik", {"stall_window": stall_window, "stall_ratio": stall_ratio}, "stall_window >= 1, 0 <= stall_ratio < 1"
        )


# ---------------------------------------------------------------------------------------------
# On reused kinematics


@dataclass(frozen=True, eq=False)
class IKOutcome:
    """The outcome of :func:`contact_ik`: final joint values (model order), final gaps per
    finger [m], iterations (of both tries when retried), success (every gap within the
    tolerance), warm (the final values come from the warm start)."""

    values: np.ndarray
    gaps: np.ndarray
    iterations: int
    success: bool
    warm: bool = False


def contact_ik(
    kinematics: HandKinematics,
    tips: FingerSet,
    start: np.ndarray,
    obj: GraspObject,
    *,
    tolerance: float = 1e-6,
    max_iterations: int = 200,
    damping: float = 1e-3,
    max_step: float = 0.2,
    stall_window: int | None = 5,
    stall_ratio: float = 0.05,
    warm_start: np.ndarray | None = None,
    warm_joints: np.ndarray | None = None,
    retry: bool = True,
) -> IKOutcome:
    """Bring the fingertips of ``tips`` onto ``obj`` from the joint values ``start`` (model
    order; clipped into the limits): :func:`solve_contact_ik`'s iteration on reused kinematics,
    the stall rule on by default. Inputs are not checked (the caller did).

    warm_start: joint values whose ``warm_joints`` (a mask over the joints; default the joints
    that move ``tips``) replace those of ``start`` for a first try; when that try fails and
    ``retry``, the IK runs again from ``start`` and keeps the better of the two (success, else
    the smaller largest gap)."""
    hand = kinematics.hand
    gaps = _KinematicGaps(kinematics, tips, obj)
    args = (tips.movable_index, hand.lower_limits, hand.upper_limits, tolerance, max_iterations, damping, max_step)

    def run(first: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, bool]:
        values = np.clip(np.asarray(first, dtype=float), hand.lower_limits, hand.upper_limits)
        values, e, _, iterations = _descend(gaps, values, *args, stall_window, stall_ratio)
        return values, e, iterations, bool(float(np.max(np.abs(e))) <= tolerance)

    if warm_start is None:
        return IKOutcome(*run(start))
    first = np.array(start, dtype=float)
    keep = tips.movable if warm_joints is None else warm_joints
    first[keep] = np.asarray(warm_start, dtype=float)[keep]
    values, e, iterations, ok = run(first)
    if ok or not retry:
        return IKOutcome(values, e, iterations, ok, True)
    values2, e2, iterations2, ok2 = run(start)
    if ok2 or np.max(np.abs(e2)) < np.max(np.abs(e)):
        return IKOutcome(values2, e2, iterations + iterations2, ok2, False)
    return IKOutcome(values, e, iterations + iterations2, ok, True)
