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

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..core.exceptions import InvalidInputError
from .collisions import Clearances, collision_model
from .model import Hand, HandPosture
from .objects import GraspObject


@dataclass(frozen=True, eq=False)
class ContactIKResult:
    """The outcome of :func:`solve_contact_ik`.

    posture: the final posture (within the joint limits); fingers: the fingers moved;
    gaps: finger -> final gap [m]; reached / unreached: fingers within / beyond ``tolerance``;
    iterations: steps taken; initial_gaps: finger -> gap at the start [m]; collision_margin:
    the clearance kept from the object by the other links [m] (None: not checked); blocking:
    link -> distance to the object [m] of the links inside the margin, or, when a finger did
    not reach, held at it (the links in the way).
    """

    posture: HandPosture
    fingers: tuple[str, ...]
    gaps: Mapping[str, float]
    reached: tuple[str, ...]
    unreached: tuple[str, ...]
    iterations: int
    tolerance: float
    initial_gaps: Mapping[str, float]
    collision_margin: float | None = None
    blocking: Mapping[str, float] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True when every chosen finger touches the object (``|gap| <= tolerance``) and, with
        a collision margin, no other link is closer to the object than the margin."""
        return not self.unreached and not self.blocking

    def message(self) -> str:
        if self.success:
            return f"all fingers in contact after {self.iterations} iterations"
        parts = []
        if self.unreached:
            gaps = [f"{f} (gap {self.gaps[f]:.4g} m)" for f in self.unreached]
            parts.append("fingers that could not reach the object: " + ", ".join(gaps))
        if self.blocking:
            links = [f"{link} ({d * 1000:.3g} mm from the object)" for link, d in self.blocking.items()]
            margin = 1000 * (self.collision_margin or 0.0)
            parts.append(f"links in the way (at or inside the {margin:.3g} mm margin): " + ", ".join(links))
        return "; ".join(parts)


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


#: The clearance a collision-aware contact IK is usually asked to keep from the object [m].
RECOMMENDED_COLLISION_MARGIN = 1e-3

#: Links within this distance beyond the margin enter the IK's constraints [m].
CLEARANCE_ACTIVATION = 5e-3

#: A link is in the way when it is closer than the margin by more than this [m].
CLEARANCE_TOLERANCE = 1e-6

#: A clearance within this of the margin holds its link there (an active constraint) [m].
CLEARANCE_ACTIVE = 1e-5

#: Weight of a clearance violation against a contact gap in the IK's merit (both in metres).
CLEARANCE_WEIGHT = 1e4


def _dls_step(A: np.ndarray, e: np.ndarray, values: np.ndarray, free: np.ndarray, lower, upper, damping) -> np.ndarray:
    """The damped least-squares step, joints pushed against their limits frozen."""
    n = values.size
    dq = np.zeros(n)
    for _ in range(n + 1):  # drop joints pushed against their limits, then re-solve
        Aa = A[:, free]
        dq = np.zeros(n)
        dq[free] = -Aa.T @ np.linalg.solve(Aa @ Aa.T + damping**2 * np.eye(Aa.shape[0]), e)
        blocked = free & (((values <= lower + 1e-12) & (dq < 0)) | ((values >= upper - 1e-12) & (dq > 0)))
        if not np.any(blocked):
            break
        free = free & ~blocked
        if not np.any(free):
            return np.zeros(n)
    return dq


def _clearance_step(
    A: np.ndarray,
    e: np.ndarray,
    values: np.ndarray,
    free: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    damping: float,
    max_step: float,
    clearances: Clearances,
    margin: float,
) -> np.ndarray:
    """The step of least ``|A dq + e|^2 + damping^2 |dq|^2`` that keeps each near link at
    ``d + grad d . dq >= margin`` (softened by slacks weighted ``CLEARANCE_WEIGHT``), within the
    joint limits and ``|dq| <= max_step``: a QP solved with ProxSuite."""
    from proxsuite import proxqp

    idx = np.flatnonzero(free)
    rows = clearances.gradients[:, idx]
    useful = np.abs(rows).max(axis=1, initial=0.0) > 1e-12 if rows.size else np.zeros(0, dtype=bool)
    rows, d = rows[useful], clearances.distances[useful]
    nf, nc = idx.size, rows.shape[0]
    Af = A[:, idx]
    H = np.zeros((nf + nc, nf + nc))
    H[:nf, :nf] = Af.T @ Af + damping**2 * np.eye(nf)
    H[nf:, nf:] = CLEARANCE_WEIGHT * np.eye(nc)
    g = np.concatenate([Af.T @ e, np.zeros(nc)])
    C = np.hstack([rows, np.eye(nc)]) if nc else None
    lo = np.concatenate([np.maximum(lower[idx] - values[idx], -max_step), np.zeros(nc)])
    hi = np.concatenate([np.minimum(upper[idx] - values[idx], max_step), np.full(nc, np.inf)])
    result = proxqp.dense.solve(
        H, g, None, None, C, (margin - d) if nc else None, np.full(nc, 1e20) if nc else None,
        l_box=lo, u_box=hi, eps_abs=1e-12, max_iter=1000,
    )
    dq = np.zeros(values.size)
    dq[idx] = np.clip(np.asarray(result.x[:nf]), lo[:nf], hi[:nf])
    return dq


def _merit(e: np.ndarray, clearances: Clearances | None, margin: float | None) -> float:
    value = float(np.sum(e**2))
    if clearances is not None and margin is not None:
        value += CLEARANCE_WEIGHT * float(np.sum(np.maximum(margin - clearances.distances, 0.0) ** 2))
    return value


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
    collision_margin: float | None = None,
) -> ContactIKResult:
    """Bring the fingertips of ``fingers`` (default: all) onto the surface of ``obj``.

    posture: the rough starting posture (mapping by joint name, vector in model order, or a
    :class:`HandPosture`); tolerance: target ``|gap|`` [m]; damping: ``lambda`` [m];
    max_step: largest joint change per iteration [rad]; collision_margin [m] (None, the
    default: collisions are not looked at; 1 mm is a good value): every other collision
    geometry of the hand (the URDF's ``<collision>``, see :mod:`handgrasp.hand.collisions`)
    keeps at least this distance from the object, as one-sided constraints of each step (a
    QP, ProxSuite); a link that cannot is reported in ``blocking``. Only the joints that move
    the chosen fingers change. Fingers that cannot reach are reported,
    not raised.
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
    if collision_margin is not None and not (math.isfinite(collision_margin) and collision_margin >= 0):
        raise InvalidInputError("ik.collision_margin", collision_margin, "must be a finite number >= 0 [m]")
    start = posture if isinstance(posture, HandPosture) and posture.hand is hand else hand.at(posture, check_limits)
    values = hand.clip(start.values.copy())
    movable = np.zeros(hand.n, dtype=bool)
    for f in fingers:
        for j in hand.finger_joints(f):
            movable[hand.joint_index(j)] = True
    lower, upper = hand.lower_limits, hand.upper_limits
    collisions = collision_model(hand) if collision_margin is not None else None

    def clearances_at(p: HandPosture) -> Clearances | None:
        if collisions is None:
            return None
        return collisions.object_clearances(
            p, obj, exclude_fingers=fingers, within=collision_margin + CLEARANCE_ACTIVATION
        )

    def clear(c: Clearances | None) -> bool:
        return c is None or bool(np.all(c.distances >= collision_margin - CLEARANCE_TOLERANCE))

    current = hand.at(values, check_limits=False)
    e, A = _gaps_and_gradients(current, obj, fingers)
    cl = clearances_at(current)
    initial = dict(zip(fingers, e.tolist()))
    iterations = 0
    while iterations < max_iterations:
        if np.all(np.abs(e) <= tolerance) and clear(cl):
            break
        assert A is not None
        if cl is None:
            dq = _dls_step(A, e, values, movable.copy(), lower, upper, damping)
        else:
            dq = _clearance_step(A, e, values, movable, lower, upper, damping, max_step, cl, collision_margin)
        biggest = float(np.max(np.abs(dq)))
        if biggest == 0.0:
            break  # every finger still out of contact is stuck at its limits
        if biggest > max_step:
            dq *= max_step / biggest
        merit = _merit(e, cl, collision_margin)
        step, accepted = 1.0, False
        while step > 1e-6:
            trial_values = np.clip(values + step * dq, lower, upper)
            trial = hand.at(trial_values, check_limits=False)
            e_trial, _ = _gaps_and_gradients(trial, obj, fingers, with_gradients=False)
            cl_trial = clearances_at(trial)
            if _merit(e_trial, cl_trial, collision_margin) < merit:
                accepted = True
                break
            step /= 2
        if not accepted:
            break  # no descent: a local minimum of the gap (out of reach)
        iterations += 1
        values = trial_values
        current = trial
        e, A = _gaps_and_gradients(current, obj, fingers)
        cl = clearances_at(current)
    gaps = dict(zip(fingers, e.tolist()))
    reached = tuple(f for f in fingers if abs(gaps[f]) <= tolerance)
    unreached = tuple(f for f in fingers if abs(gaps[f]) > tolerance)
    blocking: dict[str, float] = {}
    if cl is not None:  # inside the margin; or, when a finger fell short, held at it
        limit = collision_margin + (CLEARANCE_ACTIVE if unreached else -CLEARANCE_TOLERANCE)
        for link, d in zip(cl.links, cl.distances):
            if d < limit:
                blocking[link] = min(float(d), blocking.get(link, np.inf))
    return ContactIKResult(
        current, fingers, gaps, reached, unreached, iterations, tolerance, initial, collision_margin, blocking
    )
