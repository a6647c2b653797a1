"""A hand grasping an object at a posture: contacts, ``G``, ``J``, ``g(q)``, the task wrench.

Everything is expressed in the hand's base frame (the URDF root, Pinocchio's world).

- Contacts: where each chosen fingertip sphere touches the object (:func:`locate_contacts`),
  with the contact model and friction of :class:`FingerContact`. Contact positions are taken
  relative to the object's reference point (its frame's origin), so ``G`` maps contact
  wrenches to the object wrench about that point, in base-frame axes.
- Hand Jacobian ``J (m x n)``, rows in the order of ``x`` (docs/concepts.md): for contact ``i`` with
  frame ``R_i = [t1 t2 n]`` the rows ``R_i^T J_p`` with ``J_p`` the translational Jacobian
  (LOCAL_WORLD_ALIGNED) of the contact point taken as a point of the fingertip's link, and for
  a soft finger the row ``n^T J_w`` (angular Jacobian of that link).
- ``g_ext = g(q)`` under the chosen gravity vector [m/s^2] (base frame).
- Task wrench (what the fingers must apply, ``F = G x``): ``wrench - external_wrench`` plus,
  when the object's mass is known, the wrench that holds it against gravity,
  ``(-m g, -c x m g)`` with ``c`` the centre of mass relative to the reference point.
- Joint torques ``tau = J^T x + g_ext`` (:func:`joint_torque_report`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.contacts import MODEL_DIMS, Contact, ContactLayout, contact_frames
from ..core.exceptions import InvalidInputError
from ..core.grasp import Grasp, grasp_maps
from ..core.problems import Bounds
from ..core.spec import GraspSpec, PayloadTask
from ..core.validate import require_numbers
from .collisions import DEFAULT_REPORT_DISTANCE, CollisionReport, check_collisions
from .kinematics import FingerSet, HandKinematics, shift_jacobians
from .model import DEFAULT_GRAVITY, HandPosture
from .objects import GraspObject, Sphere, sphere_contact

#: Largest ``|gap|`` between a fingertip and the object still taken as contact [m].
DEFAULT_CONTACT_TOLERANCE = 1e-3

#: Hands whose URDF effort limits are placeholders, not the motors' (payloads come out far too
#: large with them): model or hand names containing the key, and the note printed with payloads.
PLACEHOLDER_EFFORTS = {
    "allegro": (
        "effort limits are the Allegro URDF's (15 N m per joint), a placeholder far above what the hand's "
        "motors give: payloads these limits allow are overestimates; set effort_limits (a number, joint -> "
        "value or [lower, upper], or a list in model order; in Python Hand.with_limits(effort_limits=...)) "
        "to your hand's values"
    ),
}


def urdf_effort_limits(hand: Any) -> np.ndarray:
    """The effort limits the hand's URDF gives, per joint in model order [N m] (inf: none)."""
    model = hand.model
    effort = np.array([model.effortLimit[model.joints[j].idx_v] for j in range(1, model.njoints)], dtype=float)
    effort[(effort <= 0.0) | (effort > 1e300)] = np.inf
    return effort


def effort_bounds(hand: Any, value: object = None, where: str = "effort_limits") -> tuple[np.ndarray, np.ndarray]:
    """Joint torque bounds ``(lower, upper)`` [N m], model order: the hand's limits
    (``|tau| <= hand.effort_limits``) with ``value`` overriding them:

    - None: the hand's limits (its URDF's unless given to :class:`~handgrasp.hand.model.Hand`);
    - a number ``L``: ``|tau_j| <= L`` at every joint;
    - a mapping joint name -> ``L`` or ``[lower, upper]`` (the joints not named keep theirs);
    - a list in model order of numbers ``L`` or ``[lower, upper]`` pairs.

    The same overrides for a hand object: ``hand.with_limits(effort_limits=...)`` (symmetric).
    """
    upper = np.array(hand.effort_limits, dtype=float)
    lower = -upper
    if value is None:
        return lower, upper
    names = hand.joint_names

    def is_pair(v: object) -> bool:
        return isinstance(v, (list, tuple, np.ndarray)) and np.ndim(v) == 1 and len(v) == 2

    if isinstance(value, Mapping):
        items = list(value.items())
    elif isinstance(value, (list, tuple, np.ndarray)) and any(is_pair(v) for v in value):
        if len(value) != len(names):
            raise InvalidInputError(where, value, f"a list must have one entry per joint in model order ({len(names)})")
        items = list(zip(names, value))
    else:  # a number, or a list of numbers in model order: symmetric, as the hand takes it
        upper = np.array(hand.with_limits(effort_limits=value).effort_limits, dtype=float)
        return -upper, upper
    for joint, v in items:
        i = hand.joint_index(str(joint), f"{where}.{joint}")
        if is_pair(v):
            require_numbers(f"{where}.{joint}", v)
            lo, hi = (float(b) for b in v)
            if math.isnan(lo) or math.isnan(hi) or not lo <= hi:
                raise InvalidInputError(f"{where}.{joint}", list(v), "must be [lower, upper] with lower <= upper [N m]")
            lower[i], upper[i] = lo, hi
        else:
            limit = float(hand.with_limits(effort_limits={joint: v}).effort_limits[i])
            lower[i], upper[i] = -limit, limit
    return lower, upper


def effort_limit_note(hand: Any, effort_limits: np.ndarray) -> str:
    """The warning of :data:`PLACEHOLDER_EFFORTS` when some joint still has the URDF's placeholder
    limit; '' otherwise (limits overridden, or a hand with real limits)."""
    names = f"{getattr(hand, 'name', '')} {hand.model.name}".lower()
    for key, note in PLACEHOLDER_EFFORTS.items():
        if key in names:
            urdf = urdf_effort_limits(hand)
            if np.any(np.isfinite(urdf) & (np.asarray(effort_limits) == urdf)):
                return note
    return ""


# ---------------------------------------------------------------------------------------------
# Contacts


@dataclass(frozen=True)
class FingerContact:
    """Which finger touches the object and how: contact model, ``mu`` [-], ``mu_t`` [m],
    optional first tangent ``t1`` (base frame). Validated like :class:`handgrasp.Contact`."""

    finger: str
    model: str = "pcwf"
    mu: float = 0.5
    mu_t: float | None = None
    t1: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        # a contact with bad parameters never exists: check them on a dummy contact
        Contact(
            np.zeros(3),
            np.array([0.0, 0.0, 1.0]),
            self.model,
            self.mu,
            self.mu_t,
            None if self.t1 is None else np.array([1.0, 0.0, 0.0]),
        )
        if self.t1 is not None:
            require_numbers("t1", self.t1)
            t1 = np.asarray(self.t1, dtype=float)
            if t1.shape != (3,) or not np.all(np.isfinite(t1)):
                raise InvalidInputError("t1", self.t1, "must be 3 finite numbers")
            object.__setattr__(self, "t1", tuple(float(v) for v in t1))

    @property
    def dim(self) -> int:
        return MODEL_DIMS[self.model]


@dataclass(frozen=True, eq=False)
class FingertipContact:
    """Where a fingertip touches the object, base frame.

    point: contact point on the object surface [m]; normal: inward unit normal (direction the
    finger pushes); gap: signed distance sphere-surface [m]; sphere_center: fingertip centre [m].
    """

    finger: str
    frame: str
    point: np.ndarray
    normal: np.ndarray
    gap: float
    sphere_center: np.ndarray


def locate_contacts(
    posture: HandPosture,
    obj: GraspObject,
    fingers: Sequence[str],
    tolerance: float = DEFAULT_CONTACT_TOLERANCE,
    field_name: str = "contacts",
) -> tuple[FingertipContact, ...]:
    """The contact of each finger's fingertip sphere with ``obj``.

    Raises :class:`InvalidInputError` naming the finger when ``|gap| > tolerance`` [m].
    """
    out = []
    for i, finger in enumerate(fingers):
        tip = posture.hand.fingertip(finger, f"{field_name}[{i}].finger")
        center = posture.fingertip_center(tip.finger)
        sc = sphere_contact(obj, center, tip.radius)
        if abs(sc.gap) > tolerance:
            what = "is apart from" if sc.gap > 0 else "penetrates"
            raise InvalidInputError(
                f"{field_name}[{i}].finger",
                tip.finger,
                f"fingertip {what} the object: gap {sc.gap:.6g} m, beyond the contact tolerance "
                f"{tolerance:g} m; change the posture or the object pose, or set ik: true",
            )
        center.setflags(write=False)
        out.append(FingertipContact(tip.finger, tip.frame, sc.point, sc.normal, sc.gap, center))
    return tuple(out)


def hand_jacobian(posture: HandPosture, located: Sequence[FingertipContact], contacts: Sequence[Contact]) -> np.ndarray:
    """``J (m x n)``: ``R_i^T J_p`` per contact (+ ``n^T J_w`` for soft fingers), model order."""
    rows = []
    for lc, c in zip(located, contacts):
        J6 = posture.point_jacobian(lc.frame, lc.point)
        rows.append(c.frame.T @ J6[:3])
        if c.is_soft:
            rows.append((c.normal @ J6[3:])[None, :])
    return np.vstack(rows)


def contact_jacobians(point_jacobians: np.ndarray, frames: np.ndarray, layout: ContactLayout) -> np.ndarray:
    """``J (..., m, n)`` of many contacts at once: the rows of :func:`hand_jacobian` from the
    contact points' Jacobians ``(..., k, 6, n)`` (:func:`~handgrasp.hand.kinematics.shift_jacobians`)
    and the contact frames ``(..., k, 3, 3)``, models in ``layout``."""
    J6 = np.asarray(point_jacobians, dtype=float)
    lead, n = J6.shape[:-3], J6.shape[-1]
    J = np.empty(lead + (layout.m, n))
    J[..., layout.trans.reshape(-1), :] = np.einsum("...kba,...kbn->...kan", frames, J6[..., :3, :]).reshape(
        lead + (3 * layout.k, n)
    )
    if layout.torsion.size:
        J[..., layout.torsion, :] = np.einsum(
            "...ka,...kan->...kn", frames[..., 2][..., layout.soft, :], J6[..., layout.soft, 3:, :]
        )
    return J


# ---------------------------------------------------------------------------------------------
# The grasp at a posture


def as_finger_contact(item: FingerContact | Mapping[str, Any] | str, where: str) -> FingerContact:
    """A finger contact from itself, a finger name or ``{finger, model, mu, mu_t, t1}``."""
    if isinstance(item, FingerContact):
        return item
    if isinstance(item, str):
        return FingerContact(item)
    if not isinstance(item, Mapping):
        raise InvalidInputError(where, item, "must be {finger, model, mu, mu_t} or a finger name")
    unknown = set(item) - {"finger", "model", "mu", "mu_t", "t1"}
    if unknown:
        key = sorted(unknown)[0]
        raise InvalidInputError(f"{where}.{key}", item[key], "unknown key; use finger, model, mu, mu_t, t1")
    if "finger" not in item:
        raise InvalidInputError(f"{where}.finger", None, "is required")
    try:
        return FingerContact(
            str(item["finger"]), item.get("model", "pcwf"), item.get("mu", 0.5), item.get("mu_t"), item.get("t1")
        )
    except InvalidInputError as err:
        raise InvalidInputError(f"{where}.{err.field}", err.value, err.reason) from err


def parse_force_bounds(value: object, m: int, where: str = "force_bounds") -> tuple[Any, Any]:
    """``[lower, upper]`` or ``{lower, upper}`` (numbers or m numbers each) as two arrays."""
    if value is None:
        return None, None
    if isinstance(value, Mapping):
        lo, hi = value.get("lower", -np.inf), value.get("upper", np.inf)
    elif isinstance(value, (list, tuple)) and len(value) == 2:
        lo, hi = value
    else:
        raise InvalidInputError(where, value, "must be [lower, upper] (numbers or lists of m numbers)")
    out = []
    for name, v in (("lower", lo), ("upper", hi)):
        try:
            a = np.array(v, dtype=float)
        except (TypeError, ValueError) as err:
            raise InvalidInputError(f"{where}.{name}", v, "must be a number or m numbers") from err
        if a.ndim not in (0, 1) or (a.ndim == 1 and a.shape != (m,)) or np.any(np.isnan(a)):
            raise InvalidInputError(f"{where}.{name}", v, f"must be a number or {m} numbers")
        out.append(a)
    if np.any(out[0] > out[1]):
        raise InvalidInputError(where, value, "lower > upper")
    return out[0], out[1]


@dataclass(frozen=True, eq=False)
class HandGrasp:
    """The grasp of ``object`` by the hand at ``posture``: everything a problem needs.

    grasp: contacts and ``G`` (about the object's reference point, base frame); jacobian:
    ``J (m x n)``; gravity_torques: ``g(q)`` [N m]; gravity [m/s^2]; wrench: the wrench the
    fingers must apply [N, N m] (None: none given); effort_limits: ``tau <= limit`` [N m], and
    ``tau >= -limit`` unless effort_lower [N m] is given (asymmetric ``[lower, upper]`` limits).
    """

    posture: HandPosture
    object: GraspObject
    located: tuple[FingertipContact, ...]
    finger_contacts: tuple[FingerContact, ...]
    grasp: Grasp
    jacobian: np.ndarray
    gravity_torques: np.ndarray
    gravity: np.ndarray
    wrench: np.ndarray | None
    effort_limits: np.ndarray
    force_lower: Any = None
    force_upper: Any = None
    weights: np.ndarray | None = None
    effort_lower: np.ndarray | None = None

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.posture.hand.joint_names

    @property
    def fingers(self) -> tuple[str, ...]:
        return tuple(lc.finger for lc in self.located)

    @property
    def bounds(self) -> Bounds:
        return Bounds(
            force_lower=self.force_lower,
            force_upper=self.force_upper,
            jacobian=self.jacobian,
            gravity=self.gravity_torques,
            effort_lower=-self.effort_limits if self.effort_lower is None else self.effort_lower,
            effort_upper=self.effort_limits,
        )

    def matrices(self) -> dict[str, Any]:
        """JSON-ready: grasp map, Jacobian, gravity torques, contacts, posture."""
        return {
            "grasp_map": self.grasp.G.tolist(),
            "jacobian": self.jacobian.tolist(),
            "gravity_torques": self.gravity_torques.tolist(),
            "contacts": [
                {
                    "finger": lc.finger,
                    "point": lc.point.tolist(),
                    "normal": lc.normal.tolist(),
                    "frame": c.frame.tolist(),
                    "gap": float(lc.gap),
                }
                for lc, c in zip(self.located, self.grasp.contacts)
            ],
            "posture": self.posture.as_dict(),
        }

    def payload_task(self) -> PayloadTask | None:
        """The payload question (:class:`~handgrasp.core.spec.PayloadTask`): the object's weight
        per kg as the direction, the rest of the task wrench as the base; None without gravity."""
        g = np.asarray(self.gravity, dtype=float)
        if not np.any(g):
            return None
        c = self.object.com_offset
        direction = np.concatenate([-g, -np.cross(c, g)])
        base = np.zeros(6) if self.wrench is None else np.array(self.wrench, dtype=float)
        if self.object.mass:
            base = base - self.object.holding_wrench(g)
        return PayloadTask(
            direction,
            base,
            float(np.linalg.norm(g)),
            self.joint_names,
            self.fingers,
            effort_limit_note(self.posture.hand, self.effort_limits),
        )

    def collisions(self, report_distance: float = DEFAULT_REPORT_DISTANCE) -> CollisionReport:
        """The hand's links against the object and against each other at this posture: every
        pair closer than ``report_distance`` [m], the grasp's fingertip spheres aside
        (:mod:`handgrasp.hand.collisions`)."""
        return check_collisions(
            self.posture, self.object, contact_fingers=self.fingers, report_distance=report_distance
        )

    def to_spec(self, source: str = "") -> GraspSpec:
        """The grasp and its task for the solvers, with the matrices and the collision report."""
        return GraspSpec(
            grasp=self.grasp,
            wrench=self.wrench,
            bounds=self.bounds,
            weights=self.weights,
            joint_names=self.joint_names,
            matrices=self.matrices(),
            source=source,
            payload=self.payload_task(),
            collisions=tuple(self.collisions().to_json()),
        )


def grasp_at_posture(
    posture: HandPosture,
    obj: GraspObject,
    contacts: Sequence[FingerContact | Mapping[str, Any] | str],
    *,
    gravity: Sequence[float] | np.ndarray = DEFAULT_GRAVITY,
    wrench: Sequence[float] | np.ndarray | None = None,
    external_wrench: Sequence[float] | np.ndarray | None = None,
    effort_limits: object = None,
    force_bounds: object = None,
    weights: object = None,
    tolerance: float = DEFAULT_CONTACT_TOLERANCE,
    field_name: str = "contacts",
) -> HandGrasp:
    """The grasp of ``obj`` by the hand at ``posture`` with the fingers in ``contacts``.

    gravity: [m/s^2], base frame (``g_ext = g(q)`` and the object's weight);
    wrench: the wrench the fingers must apply, as in grasp files (``F = G x``) [N, N m];
    external_wrench: a wrench acting on the object (the fingers must apply its negative);
    the object's weight is added when ``obj.mass`` is set. The task wrench is None when none
    of these is given. effort_limits: override of the hand's [N m] (a number, a mapping joint ->
    number or ``[lower, upper]``, or a list in model order; see :func:`effort_bounds`); force_bounds:
    ``[lower, upper]`` on every contact-wrench component; tolerance: contact gap [m];
    field_name: how errors name the contact list.
    """
    hand = posture.hand
    fn = field_name
    finger_contacts = tuple(as_finger_contact(c, f"{fn}[{i}]") for i, c in enumerate(contacts))
    if not finger_contacts:
        raise InvalidInputError(fn, [], "a grasp needs at least one finger in contact")
    names = [hand.fingertip(fc.finger, f"{fn}[{i}].finger").finger for i, fc in enumerate(finger_contacts)]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise InvalidInputError(f"{fn}[{i}].finger", name, "the finger is listed twice")
    located = locate_contacts(posture, obj, names, tolerance, fn)
    origin = obj.pose.position
    grasp_contacts = []
    for i, (fc, lc) in enumerate(zip(finger_contacts, located)):
        try:
            grasp_contacts.append(
                Contact(
                    lc.point - origin, lc.normal, fc.model, fc.mu, fc.mu_t, None if fc.t1 is None else np.asarray(fc.t1)
                )
            )
        except InvalidInputError as err:
            raise InvalidInputError(f"{fn}[{i}].{err.field}", err.value, err.reason) from err
    grasp = Grasp(tuple(grasp_contacts))
    J = hand_jacobian(posture, located, grasp.contacts)
    try:
        g_vec = np.array(gravity, dtype=float).reshape(3)
    except (TypeError, ValueError) as err:
        raise InvalidInputError("gravity", gravity, "must be 3 numbers [m/s^2]") from err
    if not np.all(np.isfinite(g_vec)):
        raise InvalidInputError("gravity", gravity, "must be finite")
    g_ext = posture.gravity_torques(g_vec)

    F: np.ndarray | None = None
    for name, value, sign in (("wrench", wrench, 1.0), ("external_wrench", external_wrench, -1.0)):
        if value is None:
            continue
        try:
            w = np.array(value, dtype=float).reshape(6)
        except (TypeError, ValueError) as err:
            raise InvalidInputError(name, value, "must be 6 numbers (force [N], moment [N m])") from err
        if not np.all(np.isfinite(w)):
            raise InvalidInputError(name, value, "must be finite")
        F = (np.zeros(6) if F is None else F) + sign * w
    if obj.mass is not None:
        F = (np.zeros(6) if F is None else F) + obj.holding_wrench(g_vec)

    effort_lo, effort = effort_bounds(hand, effort_limits)
    symmetric = bool(np.array_equal(effort_lo, -effort))
    lo, hi = parse_force_bounds(force_bounds, grasp.m)
    w_arr = None
    if weights is not None:
        try:
            w_arr = np.array(weights, dtype=float)
        except (TypeError, ValueError) as err:
            raise InvalidInputError("weights", weights, "must be numbers, one per contact") from err
        if w_arr.ndim == 0:
            w_arr = np.full(grasp.k, float(w_arr))
        if w_arr.shape != (grasp.k,) or not np.all(np.isfinite(w_arr)) or np.any(w_arr < 0):
            raise InvalidInputError("weights", weights, f"must be {grasp.k} finite numbers >= 0, one per contact")
    for a in (J, g_ext, g_vec) + ((F,) if F is not None else ()):
        a.setflags(write=False)
    return HandGrasp(
        posture,
        obj,
        located,
        finger_contacts,
        grasp,
        J,
        g_ext,
        g_vec,
        F,
        np.array(effort),
        lo,
        hi,
        w_arr,
        None if symmetric else effort_lo,
    )


# ---------------------------------------------------------------------------------------------
# The grasps of many postures at once


@dataclass(frozen=True, eq=False)
class GraspInputs:
    """What :func:`grasps_at_postures` needs of one posture, checked by the caller: the joint
    values (model order), the object, the contact models (``layout``), ``mu``, ``mu_t`` and
    ``t1`` per contact, gravity [m/s^2], the contact-force box (None: none), the effort limits
    [N m] and the contact tolerance [m]."""

    values: np.ndarray
    object: GraspObject
    layout: ContactLayout
    mu: tuple[float, ...]
    mu_t: tuple[float | None, ...]
    t1: tuple[np.ndarray | None, ...]
    gravity: np.ndarray
    force_lower: Any
    force_upper: Any
    effort: np.ndarray
    tolerance: float


@dataclass(frozen=True, eq=False)
class PostureGrasp:
    """The grasp at one posture: the fingertips' gaps [m]; grasp and bounds (None when a
    fingertip is farther from the object than the contact tolerance)."""

    gaps: np.ndarray
    grasp: Grasp | None
    bounds: Bounds | None


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def grasps_at_postures(
    kinematics: HandKinematics, tips: FingerSet, inputs: Sequence[GraspInputs]
) -> list[PostureGrasp]:
    """The grasps of many postures, what :func:`grasp_at_posture` builds for each (its task
    wrench aside): contacts where the fingertip spheres of ``tips`` touch the object (positions
    about its reference point, inward normals, frames), ``G``, ``J``, ``g(q)`` and the bounds.
    Pinocchio runs once per posture; the geometry and the matrices are computed for all the
    postures together. Inputs are not checked again (a bad ``t1`` still raises)."""
    B, k = len(inputs), len(tips)
    if B == 0:
        return []
    kin = kinematics
    n = kin.hand.n
    C = np.empty((B, k, 3))
    Jf = np.empty((B, k, 6, n))
    O = np.empty((B, k, 3))
    g = np.empty((B, n))
    for b, inp in enumerate(inputs):
        kin.update(inp.values, jacobians=True)
        kin.tip_state(tips, O[b], C[b], Jf[b])
        g[b] = kin.gravity_torques(inp.values, inp.gravity)
    _readonly(g)
    # the closest surface points: spheres together, other objects one by one
    D = np.empty((B, k))
    Q = np.empty((B, k, 3))
    N_out = np.empty((B, k, 3))
    spheres = [b for b, inp in enumerate(inputs) if type(inp.object) is Sphere]
    if spheres:
        centre = np.array([inputs[b].object.pose.position for b in spheres])
        radius = np.array([inputs[b].object.radius for b in spheres])  # type: ignore[attr-defined]
        diff = C[spheres] - centre[:, None, :]
        r = np.sqrt(np.einsum("bki,bki->bk", diff, diff))
        safe = r > 1e-15
        nrm = diff / np.where(safe, r, 1.0)[..., None]
        D[spheres] = r - radius[:, None]
        N_out[spheres] = nrm
        Q[spheres] = centre[:, None, :] + radius[:, None, None] * nrm
        for j in np.flatnonzero(~np.all(safe, axis=1)):  # a centre on the sphere's centre: the object decides
            b = spheres[j]
            D[b], Q[b], N_out[b] = inputs[b].object.closest_surfaces(C[b])
    for b, inp in enumerate(inputs):
        if type(inp.object) is not Sphere:
            D[b], Q[b], N_out[b] = inp.object.closest_surfaces(C[b])
    gaps = D - tips.radii
    tol = np.array([inp.tolerance for inp in inputs])
    touching = (np.abs(gaps) <= tol[:, None]).all(axis=1)
    out = [PostureGrasp(gaps[b].copy(), None, None) for b in range(B)]
    S = np.flatnonzero(touching)
    if not S.size:
        return out
    T1 = None
    if any(t is not None for b in S for t in inputs[b].t1):
        T1 = np.full((S.size, k, 3), np.nan)
        for s, b in enumerate(S):
            for i, t in enumerate(inputs[b].t1):
                if t is not None:
                    T1[s, i] = t
    nn, F = contact_frames(-N_out[S], T1)
    _readonly(nn)
    _readonly(F)
    centres = np.array([inputs[b].object.pose.position for b in S])
    P = _readonly(Q[S] - centres[:, None, :])
    J6 = shift_jacobians(Jf[S], Q[S], O[S])  # the Jacobians at the contact points
    groups: dict[tuple[str, ...], list[int]] = {}
    for s, b in enumerate(S):
        groups.setdefault(inputs[b].layout.models, []).append(s)
    for members in groups.values():
        layout = inputs[S[members[0]]].layout
        idx = np.array(members)
        G = _readonly(grasp_maps(P[idx], F[idx], layout))
        J = _readonly(contact_jacobians(J6[idx], F[idx], layout))
        for j, s in enumerate(members):
            b = S[s]
            inp = inputs[b]
            contacts = layout.contacts(P[s], nn[s], F[s], inp.mu, inp.mu_t, inp.t1)
            bounds = Bounds.from_hand(inp.force_lower, inp.force_upper, J[j], g[b], inp.effort)
            out[b] = PostureGrasp(out[b].gaps, Grasp.trusted(contacts, G[j]), bounds)
    return out


# ---------------------------------------------------------------------------------------------
# Joint torques


@dataclass(frozen=True)
class JointTorque:
    """One joint's torque for a contact wrench: ``tau = (J^T x)_j + g_j`` [N m].

    usage: ``tau / upper`` for ``tau >= 0``, ``tau / lower`` for ``tau < 0`` (``|tau| / limit``
    for symmetric limits): 1 at the limit, above 1 beyond it, 0 without a limit.
    """

    joint: str
    torque: float
    gravity: float
    lower: float
    upper: float

    @property
    def usage(self) -> float:
        bound = self.upper if self.torque >= 0 else self.lower
        if not math.isfinite(bound):
            return 0.0
        if bound == 0.0:
            return 0.0 if self.torque == 0.0 else math.inf
        return self.torque / bound

    def to_json(self) -> dict[str, Any]:
        def num(v: float) -> float | str:
            return v if math.isfinite(v) else ("inf" if v > 0 else "-inf")

        return {
            "joint": self.joint,
            "torque": self.torque,
            "gravity": self.gravity,
            "lower": num(self.lower),
            "upper": num(self.upper),
            "usage": num(self.usage),
        }


def joint_torque_report(spec: GraspSpec | HandGrasp, x: Sequence[float] | np.ndarray) -> tuple[JointTorque, ...]:
    """Per joint (model order): ``tau = J^T x + g_ext`` for the contact wrench ``x`` and its use
    of the effort limits. ``spec`` must carry a Jacobian (a hand grasp)."""
    bounds = spec.bounds
    if bounds.jacobian is None:
        raise InvalidInputError("jacobian", None, "joint torques need a hand Jacobian")
    x = np.asarray(x, dtype=float)
    if x.shape != (bounds.jacobian.shape[0],):
        raise InvalidInputError("force", x.tolist(), f"must have {bounds.jacobian.shape[0]} components")
    tau = bounds.joint_torques(x)
    assert tau is not None and bounds.gravity is not None
    assert bounds.effort_lower is not None and bounds.effort_upper is not None
    names = spec.joint_names or tuple(f"joint[{j}]" for j in range(tau.size))
    return tuple(
        JointTorque(
            names[j],
            float(tau[j]),
            float(bounds.gravity[j]),
            float(bounds.effort_lower[j]),
            float(bounds.effort_upper[j]),
        )
        for j in range(tau.size)
    )
