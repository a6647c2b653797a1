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

With a ``collision_margin`` (:func:`solve_contact_ik`), every other link of the hand keeps that
distance from the object: each step is then the least-squares step above subject to
``d_l + grad d_l . dq >= margin`` for the links near the object (a QP solved with ProxSuite,
the constraints softened by weighted slacks), and a link that keeps a finger from reaching
is named in :attr:`ContactIKResult.blocking`. Before it gives up, each failing finger is
re-seeded alone from a coarse grid over its joints (``restarts``, see :func:`solve_contact_ik`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..core.exceptions import InvalidInputError
from .collisions import Clearances, collision_model
from .kinematics import FingerSet, HandKinematics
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
    not reach, held at it (the links in the way); restarts: the per-finger re-seeds tried.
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
    restarts: int = 0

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


def _merit(e: np.ndarray, clearances: Clearances, margin: float) -> float:
    """The collision-aware IK's merit: squared gaps plus weighted squared margin violations [m^2]."""
    violation = np.maximum(margin - clearances.distances, 0.0)
    return float(np.sum(e**2)) + CLEARANCE_WEIGHT * float(np.sum(violation**2))


def _descend_with_clearance(
    hand: Hand,
    obj: GraspObject,
    fingers: tuple[str, ...],
    values: np.ndarray,
    movable: np.ndarray,
    tolerance: float,
    max_iterations: int,
    damping: float,
    max_step: float,
    margin: float,
    exclude: tuple[str, ...] | None = None,
    links: frozenset[str] | None = None,
) -> tuple[HandPosture, np.ndarray, np.ndarray, int, Clearances]:
    """The iteration of :func:`_descend` with every other link of the hand kept ``margin`` [m]
    from the object: each step a QP (:func:`_clearance_step`), each trial judged by
    :func:`_merit`. Returns the final posture, gaps, initial gaps, iterations and clearances.

    exclude: the fingers whose tip spheres are left out of the clearances (default
    ``fingers``); links: only these links' clearances are looked at (default all)."""
    collisions = collision_model(hand)
    lower, upper = hand.lower_limits, hand.upper_limits
    exclude = fingers if exclude is None else exclude

    def clearances_at(p: HandPosture) -> Clearances:
        cl = collisions.object_clearances(p, obj, exclude_fingers=exclude, within=margin + CLEARANCE_ACTIVATION)
        if links is None:
            return cl
        keep = np.array([link in links for link in cl.links], dtype=bool)
        return Clearances(
            links=tuple(link for link, k in zip(cl.links, keep) if k),
            distances=cl.distances[keep],
            gradients=cl.gradients[keep],
        )

    current = hand.at(values, check_limits=False)
    e, A = _gaps_and_gradients(current, obj, fingers)
    cl = clearances_at(current)
    initial = e
    iterations = 0
    while iterations < max_iterations:
        if np.all(np.abs(e) <= tolerance) and np.all(cl.distances >= margin - CLEARANCE_TOLERANCE):
            break
        assert A is not None
        dq = _clearance_step(A, e, values, movable, lower, upper, damping, max_step, cl, margin)
        biggest = float(np.max(np.abs(dq)))
        if biggest == 0.0:
            break  # every finger still out of contact is stuck at its limits
        if biggest > max_step:
            dq *= max_step / biggest
        merit = _merit(e, cl, margin)
        step, accepted = 1.0, False
        while step > 1e-6:
            trial_values = np.clip(values + step * dq, lower, upper)
            trial = hand.at(trial_values, check_limits=False)
            e_trial, _ = _gaps_and_gradients(trial, obj, fingers, with_gradients=False)
            cl_trial = clearances_at(trial)
            if _merit(e_trial, cl_trial, margin) < merit:
                accepted = True
                break
            step /= 2
        if not accepted:
            break  # no descent: a local minimum of the gaps and the clearance violations
        iterations += 1
        values, current = trial_values, trial
        e, A = _gaps_and_gradients(current, obj, fingers)
        cl = cl_trial
    return current, e, initial, iterations, cl


#: Re-seeds per finger (group of fingers sharing joints) of the collision-aware contact IK.
DEFAULT_RESTARTS = 8

#: The seeds tried, in order (bench switch): "free" the finger's contact IK without the margin,
#: "mid" the middle of its joint ranges, "random" uniform in its joint ranges.
RESTART_SEEDS: tuple[str, ...] = ("grid",)


def _finger_groups(hand: Hand, fingers: tuple[str, ...]) -> list[tuple[tuple[str, ...], np.ndarray]]:
    """The chosen fingers grouped by shared joints (connected components), each group with
    the indices of its joints: fingers of one group move together, groups independently."""
    joints = {f: {hand.joint_index(j) for j in hand.finger_joints(f)} for f in fingers}
    groups: list[tuple[list[str], set[int]]] = []
    for f in fingers:
        merged = [g for g in groups if g[1] & joints[f]]
        members, idx = [f], set(joints[f])
        for g in merged:
            groups.remove(g)
            members = g[0] + members
            idx |= g[1]
        groups.append((members, idx))
    order = {f: i for i, f in enumerate(fingers)}
    out = [(tuple(sorted(m, key=order.__getitem__)), np.array(sorted(i), dtype=int)) for m, i in groups]
    return sorted(out, key=lambda g: order[g[0][0]])


def _moved_links(hand: Hand, joints: np.ndarray) -> frozenset[str]:
    """The collision links that the joints (indices) move."""
    model = hand.model
    ids = {int(model.getJointId(hand.joint_names[int(j)])) for j in joints}
    names = set()
    for link in set(collision_model(hand).links):
        frame = model.frames[model.getFrameId(link)]
        if ids & set(model.supports[frame.parentJoint]):
            names.add(link)
    return frozenset(names)


def _group_failures(
    e: np.ndarray, cl: Clearances, links: frozenset[str], tolerance: float, margin: float
) -> tuple[int, float]:
    """(failing count, merit) of a group: its fingers out of contact, plus one when one of its
    links is inside the margin; the merit of :func:`_merit` on its gaps and links."""
    unreached = int(np.sum(np.abs(e) > tolerance))
    inside = [d for link, d in zip(cl.links, cl.distances) if link in links]
    d = np.array(inside)
    violated = bool(np.any(d < margin - CLEARANCE_TOLERANCE)) if d.size else False
    merit = float(np.sum(e**2)) + CLEARANCE_WEIGHT * float(np.sum(np.maximum(margin - d, 0.0) ** 2))
    return unreached + int(violated), merit


#: Grid points per joint of the restarts' seed grid, by the number of joints re-seeded.
def _grid_levels(k: int) -> int:
    return max(2, int(GRID_EVALUATIONS ** (1.0 / k)))


#: The most postures of the seed grid evaluated per finger group.
GRID_EVALUATIONS = 300


def _grid_seeds(hand: Hand, idx: np.ndarray, values: np.ndarray, status, count: int) -> list[np.ndarray]:
    """The ``count`` best points (by failing count, then merit) of a grid over the joints
    ``idx`` (``_grid_levels`` points per joint, the limits included), the others at ``values``."""
    lower, upper = hand.lower_limits[idx], hand.upper_limits[idx]
    levels = _grid_levels(idx.size)
    axes = [np.linspace(lo, hi, levels) for lo, hi in zip(lower, upper)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, idx.size)
    scored = []
    for k, point in enumerate(points):
        v = values.copy()
        v[idx] = point
        scored.append((status(v), k))
    scored.sort()
    return [points[k] for _, k in scored[:count]]


def _restart_fingers(
    hand: Hand,
    obj: GraspObject,
    fingers: tuple[str, ...],
    values: np.ndarray,
    movable: np.ndarray,
    tolerance: float,
    max_iterations: int,
    damping: float,
    max_step: float,
    margin: float,
    restarts: int,
    start: np.ndarray,
) -> tuple[np.ndarray, int, int]:
    """Re-seed the failing fingers of a collision-aware solution one group at a time (see
    :func:`solve_contact_ik`). Returns the joint values, the iterations and the restarts."""
    values = values.copy()
    lower, upper = hand.lower_limits, hand.upper_limits
    collisions = collision_model(hand)
    total_iterations = total_restarts = 0
    for group, idx in _finger_groups(hand, fingers):
        idx = idx[movable[idx]]
        if idx.size == 0:
            continue
        mask = np.zeros(hand.n, dtype=bool)
        mask[idx] = True
        links = _moved_links(hand, idx)
        args = (tolerance, max_iterations, damping, max_step, margin)

        def status(v: np.ndarray, group: tuple[str, ...] = group, links: frozenset[str] = links) -> tuple[int, float]:
            p = hand.at(v, check_limits=False)
            e, _ = _gaps_and_gradients(p, obj, group, with_gradients=False)
            cl = collisions.object_clearances(p, obj, exclude_fingers=fingers, within=margin + CLEARANCE_ACTIVATION)
            return _group_failures(e, cl, links, tolerance, margin)

        best = status(values)
        if best[0] == 0:
            continue
        free = values.copy()  # out of reach without the margin: no seed can help
        free[idx] = start[idx]
        free, e_free, _, it = _descend(_PostureGaps(hand, obj, group), free, idx, lower, upper, *args[:4], 10, 0.05)
        total_iterations += it
        if float(np.max(np.abs(e_free))) > tolerance:
            continue
        best_values = values[idx].copy()
        rng = np.random.default_rng(hand.fingers.index(group[0]))
        seeds: list[object] = []
        for kind in RESTART_SEEDS:
            if kind == "random":
                seeds += [kind] * restarts
            elif kind == "grid":
                seeds += list(_grid_seeds(hand, idx, values, status, restarts))
            else:
                seeds.append(kind)
        for kind in seeds[:restarts]:
            seed = values.copy()
            if isinstance(kind, np.ndarray):
                seed[idx] = kind
            elif kind == "free":
                seed[idx] = start[idx]
                seed, _, _, it = _descend(
                    _PostureGaps(hand, obj, group), seed, idx, lower, upper, *args[:4], None, 0.05
                )
                total_iterations += it
            elif kind == "mid":
                seed[idx] = 0.5 * (lower[idx] + upper[idx])
            else:
                seed[idx] = rng.uniform(lower[idx], upper[idx])
            p, _, _, it, _ = _descend_with_clearance(hand, obj, group, seed, mask, *args, exclude=fingers, links=links)
            total_iterations += it
            total_restarts += 1
            trial = status(p.values)
            if trial < best:
                best, best_values = trial, p.values[idx].copy()
            if best[0] == 0:
                break
        values[idx] = best_values
    return values, total_iterations, total_restarts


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
    collision_margin: float | None = None,
    restarts: int = DEFAULT_RESTARTS,
) -> ContactIKResult:
    """Bring the fingertips of ``fingers`` (default: all) onto the surface of ``obj``.

    posture: the rough starting posture (mapping by joint name, vector in model order, or a
    :class:`HandPosture`); tolerance: target ``|gap|`` [m]; damping: ``lambda`` [m];
    max_step: largest joint change per iteration [rad]; stall_window, stall_ratio: stop when
    the sum of squared gaps shrank by less than ``stall_ratio`` over the last ``stall_window``
    iterations (None: never); collision_margin [m] (None, the default: collisions are not
    looked at; 1 mm is a good value): every other collision geometry of the hand (the URDF's
    ``<collision>``, see :mod:`handgrasp.hand.collisions`) keeps at least this distance from
    the object, as one-sided constraints of each step (a QP, ProxSuite; the stall rule does not
    apply); a link that cannot is reported in ``blocking``. Only the joints that move the
    chosen fingers change. Fingers that cannot reach are reported, not raised. The default
    here is no margin; hand documents and sweeps use :data:`RECOMMENDED_COLLISION_MARGIN`
    (1 mm) unless they say null.

    restarts (with a margin): that IK is local and often stops with a finger short of the
    object, a link held at the margin. Fingers move independent joints, so each group of
    fingers sharing joints (usually one finger) that fails (out of contact, or one of its links
    inside the margin) is re-seeded alone, the other fingers kept at their values: first the
    finger's contact IK without the margin is run from ``posture`` (when even it cannot reach,
    nothing is tried); then, in order, the best ``restarts`` points (fewest failures, then
    smallest merit) of a grid over the group's joints (limits included, about
    ``GRID_EVALUATIONS`` = 300 postures) seed the collision-aware IK of that group, until one
    keeps the margin with every tip in contact. The best try is kept (fewest failures, then
    smallest merit; the local result when no try beats it). Deterministic (no random numbers);
    ``ContactIKResult.restarts`` counts the tries; 0 turns restarts off.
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
    if collision_margin is not None and not (math.isfinite(collision_margin) and collision_margin >= 0):
        raise InvalidInputError("ik.collision_margin", collision_margin, "must be a finite number >= 0 [m]")
    if isinstance(restarts, bool) or not isinstance(restarts, (int, np.integer)) or restarts < 0:
        raise InvalidInputError("ik.restarts", restarts, "must be an integer >= 0")
    start = posture if isinstance(posture, HandPosture) and posture.hand is hand else hand.at(posture, check_limits)
    values = hand.clip(start.values.copy())
    movable = np.zeros(hand.n, dtype=bool)
    for f in fingers:
        for j in hand.finger_joints(f):
            movable[hand.joint_index(j)] = True
    blocking: dict[str, float] = {}
    n_restarts = 0
    if collision_margin is None:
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
    else:
        current, e, e0, iterations, cl = _descend_with_clearance(
            hand, obj, fingers, values, movable, tolerance, max_iterations, damping, max_step, collision_margin
        )
        unreached_first = bool(np.any(np.abs(e) > tolerance))
        limit = collision_margin + (CLEARANCE_ACTIVE if unreached_first else -CLEARANCE_TOLERANCE)
        if restarts > 0 and (unreached_first or bool(np.any(cl.distances < limit))):
            new_values, more, n_restarts = _restart_fingers(
                hand, obj, fingers, current.values, movable, tolerance, max_iterations, damping, max_step,
                collision_margin, restarts, values,
            )
            iterations += more
            if n_restarts and not np.array_equal(new_values, current.values):
                current = hand.at(new_values, check_limits=False)
                e, _ = _gaps_and_gradients(current, obj, fingers, with_gradients=False)
                cl = collision_model(hand).object_clearances(
                    current, obj, exclude_fingers=fingers, within=collision_margin + CLEARANCE_ACTIVATION
                )
    initial = dict(zip(fingers, e0.tolist()))
    gaps_out = dict(zip(fingers, e.tolist()))
    reached = tuple(f for f in fingers if abs(gaps_out[f]) <= tolerance)
    unreached = tuple(f for f in fingers if abs(gaps_out[f]) > tolerance)
    if collision_margin is not None:  # inside the margin; or, when a finger fell short, held at it
        limit = collision_margin + (CLEARANCE_ACTIVE if unreached else -CLEARANCE_TOLERANCE)
        for link, d in zip(cl.links, cl.distances):
            if d < limit:
                blocking[link] = min(float(d), blocking.get(link, np.inf))
    return ContactIKResult(
        current, fingers, gaps_out, reached, unreached, iterations, tolerance, initial, collision_margin, blocking,
        n_restarts,
    )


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
