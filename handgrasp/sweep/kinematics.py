"""The per-sample kinematics of a sweep, kept small: one Pinocchio ``Data`` reused sample after
sample, the fingertip geometry of every finger at once, and the grasps of a whole chunk built
together.

This is the computation of :func:`handgrasp.hand.contact_ik.solve_contact_ik` followed by
:func:`handgrasp.hand.hand_grasp.grasp_at_posture` (the tests check both against them), without the
per-call overheads that dominate at thousands of samples per second:

- :class:`HandWorkspace` runs ``computeJointJacobians`` + ``updateFramePlacements`` once per
  evaluation on a reused ``Data`` (``Hand.at`` builds a new ``Data`` and runs three passes),
  and ``computeGeneralizedGravity`` on a model kept per gravity vector (``gravity_torques``
  copies the model on every call);
- :func:`contact_ik` is the same damped least-squares iteration, on the joints that move the
  chosen fingers only, with the sphere's gap computed without rotations; it stops when the
  gaps stall (a finger out of reach) instead of creeping on to ``max_iterations``, and skips
  the last Jacobian when the trial step already lands within the tolerance;
- :func:`assemble_batch` builds the contacts, frames, ``G``, ``J``, ``g(q)`` and bounds of many
  samples with array operations over the whole batch. The contacts, grasps and bounds it
  returns are the ordinary frozen dataclasses holding what their constructors compute
  (checked by the tests), built without running the constructors' checks again on inputs the
  sweep validated (unit normals from the geometry, friction parameters per parameter value,
  finite Jacobians). :func:`make_contacts`, :func:`make_grasp`, :func:`hand_jacobian` are the
  same for one sample.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..core.contacts import MODEL_DIMS, Contact
from ..core.exceptions import InvalidInputError
from ..core.grasp import RANK_RTOL, Grasp
from ..core.problems import Bounds
from ..hand.model import Hand
from ..hand.objects import Box, Cylinder, GraspObject, Sphere

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_EYE = np.eye(3)


# ---------------------------------------------------------------------------------------------
# Geometry of several points at once


def closest_surfaces(obj: GraspObject, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Signed distance (k,), closest surface point (k, 3) and outward normal (k, 3) of each
    point (k, 3), base frame, as ``obj.closest_surface`` gives them one by one."""
    if isinstance(obj, Sphere):  # in the base frame: no rotation needed
        diff = points - obj.pose.position
        r = np.sqrt(np.einsum("ki,ki->k", diff, diff))
        small = r <= 1e-15
        if np.any(small):
            d, q, n = _sphere_local(obj, (points - obj.pose.position) @ obj.pose.rotation)
            return d, q @ obj.pose.rotation.T + obj.pose.position, n @ obj.pose.rotation.T
        n = diff / r[:, None]
        return r - obj.radius, obj.pose.position + obj.radius * n, n
    R = obj.pose.rotation
    p = (points - obj.pose.position) @ R  # R^T (p - o), row by row
    if isinstance(obj, Box):
        d, q, n = _box_local(obj, p)
    elif isinstance(obj, Cylinder):
        d, q, n = _cylinder_local(obj, p)
    else:
        out = [obj.closest_surface(c) for c in points]
        return (
            np.array([s.distance for s in out]),
            np.array([s.point for s in out]),
            np.array([s.normal for s in out]),
        )
    return d, q @ R.T + obj.pose.position, n @ R.T


def _sphere_local(obj: Sphere, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r = np.sqrt(np.einsum("ki,ki->k", p, p))
    small = r <= 1e-15
    n = np.where(small[:, None], np.array([0.0, 0.0, 1.0]), p / np.where(small, 1.0, r)[:, None])
    return r - obj.radius, obj.radius * n, n


def _box_local(obj: Box, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    h = obj.size / 2
    excess = np.abs(p) - h
    outside = np.any(excess > 0, axis=1)
    # outside: the clipped point
    q_out = np.clip(p, -h, h)
    diff = p - q_out
    d_out = np.sqrt(np.einsum("ki,ki->k", diff, diff))
    n_out = diff / np.where(outside, d_out, 1.0)[:, None]
    # inside: the nearest face
    k = np.argmax(excess, axis=1)
    rows = np.arange(p.shape[0])
    sign = np.where(p[rows, k] >= 0, 1.0, -1.0)
    q_in = p.copy()
    q_in[rows, k] = sign * h[k]
    n_in = np.zeros_like(p)
    n_in[rows, k] = sign
    d_in = excess[rows, k]
    o = outside[:, None]
    return np.where(outside, d_out, d_in), np.where(o, q_out, q_in), np.where(o, n_out, n_in)


def _cylinder_local(obj: Cylinder, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    R, hz = obj.radius, obj.height / 2
    rho = np.hypot(p[:, 0], p[:, 1])
    axis = rho <= 1e-15
    safe = np.where(axis, 1.0, rho)
    u = np.where(axis[:, None], np.array([1.0, 0.0, 0.0]), np.stack([p[:, 0] / safe, p[:, 1] / safe, 0 * rho], 1))
    d_side, d_cap = rho - R, np.abs(p[:, 2]) - hz
    sz = np.where(p[:, 2] >= 0, 1.0, -1.0)
    outside = (d_side > 0) | (d_cap > 0)
    rho_c, z_c = np.minimum(rho, R), np.clip(p[:, 2], -hz, hz)
    q_out = rho_c[:, None] * u + np.stack([0 * rho, 0 * rho, z_c], 1)
    diff = p - q_out
    d_out = np.sqrt(np.einsum("ki,ki->k", diff, diff))
    n_out = diff / np.where(outside, d_out, 1.0)[:, None]
    side = d_side > d_cap
    q_side = R * u + np.stack([0 * rho, 0 * rho, p[:, 2]], 1)
    q_cap = np.stack([p[:, 0], p[:, 1], sz * hz], 1)
    n_cap = np.stack([0 * rho, 0 * rho, sz], 1)
    d_in = np.where(side, d_side, d_cap)
    q_in = np.where(side[:, None], q_side, q_cap)
    n_in = np.where(side[:, None], u, n_cap)
    o = outside[:, None]
    return np.where(outside, d_out, d_in), np.where(o, q_out, q_in), np.where(o, n_out, n_in)


# ---------------------------------------------------------------------------------------------
# The hand's kinematics, reused


def _skew_rows(r: np.ndarray) -> np.ndarray:
    """Skew matrices (k, 3, 3) of the rows of ``r`` (k, 3)."""
    S = np.zeros(r.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -r[..., 2], r[..., 1]
    S[..., 1, 0], S[..., 1, 2] = r[..., 2], -r[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -r[..., 1], r[..., 0]
    return S


class HandWorkspace:
    """One hand's Pinocchio model and a reused ``Data``: fingertip centres, point Jacobians and
    gravity torques at joint values given one per joint in model order (``Hand.joint_names``).

    ``update(values, jacobians)`` computes the kinematics once; the queries after it read them.
    """

    def __init__(self, hand: Hand) -> None:
        self.hand = hand
        self.model = hand.model
        self.data = self.model.createData()
        self._one_dof = all(self.model.joints[j].nq == 1 for j in range(1, self.model.njoints))
        self._gravity: dict[tuple[float, float, float], tuple[pin.Model, pin.Data]] = {}
        self._values: np.ndarray | None = None
        self._jacobians = False

    def tips(self, fingers: Sequence[str]) -> FingerSet:
        return FingerSet(self.hand, fingers)

    def config(self, values: np.ndarray) -> np.ndarray:
        return np.array(values, dtype=float) if self._one_dof else self.hand.config(values)

    def update(self, values: np.ndarray, jacobians: bool = True) -> None:
        """Forward kinematics (and the joint Jacobians) at ``values``; skipped when current."""
        if self._values is not None and (self._jacobians or not jacobians) and np.array_equal(values, self._values):
            return
        q = self.config(values)
        if jacobians:
            pin.computeJointJacobians(self.model, self.data, q)
        else:
            pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        self._values = np.array(values, dtype=float)
        self._jacobians = jacobians

    def centers(self, tips: FingerSet) -> np.ndarray:
        """Fingertip sphere centres (k, 3) [m], base frame."""
        oMf = self.data.oMf
        if tips.at_origin:
            return np.array([oMf[f].translation for f in tips.frame_ids])
        return np.array([oMf[f].rotation @ c + oMf[f].translation for f, c in zip(tips.frame_ids, tips.centers)])

    def center_jacobians(self, tips: FingerSet, centers: np.ndarray) -> np.ndarray:
        """``(k, 3, n)``: the translational Jacobians of the fingertip centres."""
        if not tips.at_origin:
            return self.point_jacobians(tips, centers)[:, :3]
        assert self._jacobians, "update(values, jacobians=True) first"
        return np.array([pin.getFrameJacobian(self.model, self.data, f, _LWA)[:3] for f in tips.frame_ids])

    def point_jacobians(self, tips: FingerSet, points: np.ndarray) -> np.ndarray:
        """``(k, 6, n)``: for each tip, the Jacobian of ``points[i]`` taken as fixed on the tip's
        link (linear rows 0-2, angular rows 3-5, base-frame axes), as ``HandPosture.point_jacobian``."""
        assert self._jacobians, "update(values, jacobians=True) first"
        J = np.array([pin.getFrameJacobian(self.model, self.data, f, _LWA) for f in tips.frame_ids])
        origins = np.array([self.data.oMf[f].translation for f in tips.frame_ids])
        J[:, :3] -= np.einsum("kab,kbn->kan", _skew_rows(points - origins), J[:, 3:])
        return J

    def gravity_torques(self, values: np.ndarray, gravity: np.ndarray) -> np.ndarray:
        """``g(q)`` [N m] under ``gravity`` [m/s^2] (base frame)."""
        key = (float(gravity[0]), float(gravity[1]), float(gravity[2]))
        if key not in self._gravity:
            model = pin.Model(self.model)
            model.gravity = pin.Motion(np.array(key), np.zeros(3))
            self._gravity[key] = (model, model.createData())
        model, data = self._gravity[key]
        return pin.computeGeneralizedGravity(model, data, self.config(values)).copy()


class FingerSet:
    """Fingers in a fixed order: their tip frames, sphere radii [m] and centres (tip frame),
    and the joints that move them (``movable``, a mask over the model's joints)."""

    def __init__(self, hand: Hand, fingers: Sequence[str]) -> None:
        tips = [hand.fingertip(f) for f in fingers]
        self.fingers = tuple(t.finger for t in tips)
        self.frames = tuple(t.frame for t in tips)
        self.frame_ids = tuple(hand.model.getFrameId(t.frame) for t in tips)
        self.radii = np.array([t.radius for t in tips])
        self.centers = tuple(np.asarray(t.center, dtype=float) for t in tips)
        self.at_origin = all(not np.any(c) for c in self.centers)
        movable = np.zeros(hand.n, dtype=bool)
        for f in self.fingers:
            for j in hand.finger_joints(f):
                movable[hand.joint_index(j)] = True
        self.movable = movable
        self.movable_index = np.flatnonzero(movable)


# ---------------------------------------------------------------------------------------------
# Contact IK


@dataclass(frozen=True, eq=False)
class IKOutcome:
    """Final joint values (model order), gaps per finger [m], iterations, success."""

    values: np.ndarray
    gaps: np.ndarray
    iterations: int
    success: bool


def _gaps(ws: HandWorkspace, tips: FingerSet, obj: GraspObject, values: np.ndarray, gradients: bool):
    """Gaps ``e = d(c) - r`` (k,) and their gradients ``n^T J_c`` (k, n) [m, m/rad]."""
    ws.update(values, jacobians=gradients)
    c = ws.centers(tips)
    if isinstance(obj, Sphere):  # about the centre: no rotation needed
        diff = c - obj.pose.position
        r = np.sqrt(np.einsum("ki,ki->k", diff, diff))
        e = r - obj.radius - tips.radii
        if not gradients:
            return e, None
        small = r <= 1e-15
        n = diff / np.where(small, 1.0, r)[:, None]
        if np.any(small):
            n[small] = obj.pose.rotation @ np.array([0.0, 0.0, 1.0])
    else:
        d, _, n = closest_surfaces(obj, c)
        e = d - tips.radii
        if not gradients:
            return e, None
    return e, np.einsum("ka,kan->kn", n, ws.center_jacobians(tips, c))


def contact_ik(
    ws: HandWorkspace,
    tips: FingerSet,
    start: np.ndarray,
    obj: GraspObject,
    *,
    tolerance: float = 1e-6,
    max_iterations: int = 200,
    damping: float = 1e-3,
    max_step: float = 0.2,
    stall_window: int = 5,
    stall_ratio: float = 0.05,
) -> IKOutcome:
    """Bring the fingertips of ``tips`` onto ``obj`` from the joint values ``start``.

    The algorithm of :func:`handgrasp.hand.contact_ik.solve_contact_ik` (damped least squares on the
    gaps ``e_i = d(c_i) - r_i``, steps limited to ``max_step`` [rad], halved until the gaps
    decrease, projected onto the joint limits, joints pushed against a limit frozen), with one
    addition: it gives up when the sum of squared gaps has shrunk by less than ``stall_ratio``
    over the last ``stall_window`` iterations (a finger out of reach creeps along its limits
    for hundreds of tiny steps; a finger that reaches converges quadratically).
    """
    hand = ws.hand
    values = np.clip(np.asarray(start, dtype=float), hand.lower_limits, hand.upper_limits)
    idx = tips.movable_index  # only these joints move (dq is zero elsewhere)
    lower, upper = hand.lower_limits[idx], hand.upper_limits[idx]
    reg = damping**2 * np.eye(len(tips.fingers))
    e, A = _gaps(ws, tips, obj, values, True)
    iterations = 0
    merit = float(e @ e)
    merits = [merit]
    while iterations < max_iterations:
        if float(np.max(np.abs(e))) <= tolerance:
            break
        if iterations >= stall_window and merit > (1.0 - stall_ratio) * merits[-1 - stall_window]:
            break
        assert A is not None
        q = values[idx]
        Am = A[:, idx]
        at_lower = q <= lower + 1e-12
        at_upper = q >= upper - 1e-12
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
        biggest = float(np.max(np.abs(dq)))
        if biggest == 0.0:
            break  # every finger still out of contact is stuck at its limits
        if biggest > max_step:
            dq *= max_step / biggest
        step, accepted = 1.0, False
        trial = values
        while step > 1e-6:
            trial = values.copy()
            trial[idx] = np.minimum(np.maximum(q + step * dq, lower), upper)
            e_trial, _ = _gaps(ws, tips, obj, trial, False)
            if float(e_trial @ e_trial) < merit:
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
        e, A = _gaps(ws, tips, obj, values, True)
        merit = float(e @ e)
        merits.append(merit)
    return IKOutcome(values, e, iterations, bool(float(np.max(np.abs(e))) <= tolerance))


# ---------------------------------------------------------------------------------------------
# The grasp at the final posture


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise ``a x b`` with broadcasting (the formula of ``np.cross``, without its overhead)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def contact_frames(normals: np.ndarray, t1: Sequence[np.ndarray | None]) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (k, 3) and frames ``[t1 t2 n]`` (k, 3, 3) as :class:`Contact` builds them:
    the canonical ``t1`` (docs/concepts.md) unless one is given, projected and normalized."""
    n = normals / np.sqrt(np.einsum("ki,ki->k", normals, normals))[:, None]
    e = _EYE[np.argmin(np.abs(n), axis=1)]  # e_k, k = argmin |n_k| (the first on ties)
    given = [i for i, t in enumerate(t1) if t is not None]
    for i in given:
        e[i] = t1[i]
    t = e - np.einsum("ki,ki->k", e, n)[:, None] * n
    length = np.sqrt(np.einsum("ki,ki->k", t, t))
    for i in given:
        if length[i] < 1e-9 * max(1.0, float(np.linalg.norm(t1[i]))):  # type: ignore[arg-type]
            raise InvalidInputError(f"contacts[{i}].t1", list(t1[i]), "must not be parallel to the normal")  # type: ignore[arg-type]
    t = t / length[:, None]
    t2 = _cross(n, t)
    return n, np.stack([t, t2, n], axis=2)


class ContactLayout:
    """Where each contact's components sit in ``x`` (and the columns of ``G``, rows of ``J``):
    ``trans`` (k, 3) the tangential-tangential-normal components, ``soft`` the contacts with a
    torsion component and ``torsion`` its index; ``m`` in all."""

    def __init__(self, models: Sequence[str]) -> None:
        dims = [MODEL_DIMS[m] for m in models]
        offsets = np.concatenate([[0], np.cumsum(dims)]).astype(int)
        self.models = tuple(models)
        self.m = int(offsets[-1])
        self.trans = offsets[:-1, None] + np.arange(3)[None, :]
        self.soft = np.array([d == 4 for d in dims])
        self.torsion = offsets[:-1][self.soft] + 3


def make_contacts(
    positions: np.ndarray,
    normals: np.ndarray,
    models: Sequence[str],
    mu: Sequence[float],
    mu_t: Sequence[float | None],
    t1: Sequence[np.ndarray | None],
    frames: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[Contact, ...]:
    """The contacts, built at once (validated inputs: finite, unit-able normals, ``mu > 0``,
    ``mu_t > 0`` for soft fingers, ``t1`` not along the normal); ``frames``: the result of
    :func:`contact_frames` when already computed."""
    n, F = contact_frames(normals, t1) if frames is None else frames
    P = np.array(positions, dtype=float)
    for a in (P, n, F):
        a.setflags(write=False)
    out = []
    for i in range(len(models)):
        c = object.__new__(Contact)
        given = None
        if t1[i] is not None:
            given = np.array(t1[i], dtype=float)
            given.setflags(write=False)
        # rows of read-only arrays are read-only views: as Contact keeps its own arrays
        c.__dict__.update(
            position=P[i],
            normal=n[i],
            model=models[i],
            mu=float(mu[i]),
            mu_t=None if mu_t[i] is None else float(mu_t[i]),  # type: ignore[arg-type]
            t1=given,
            frame=F[i],
        )
        out.append(c)
    return tuple(out)


def grasp_map(P: np.ndarray, F: np.ndarray, layout: ContactLayout) -> np.ndarray:
    """``G (6 x m)`` from contact positions (k, 3) and frames (k, 3, 3): columns ``[d; p x d]``
    for ``d`` = t1, t2, n, and ``[0; n]`` for soft fingers (``compute_grasp_map``)."""
    D = np.swapaxes(F, 1, 2)  # (k, axis, xyz)
    G = np.zeros((6, layout.m))
    cols = layout.trans.reshape(-1)
    G[:3, cols] = D.reshape(-1, 3).T
    G[3:, cols] = _cross(P[:, None, :], D).reshape(-1, 3).T
    G[3:, layout.torsion] = F[layout.soft, :, 2].T
    return G


def make_grasp(
    contacts: tuple[Contact, ...], G: np.ndarray | None = None, layout: ContactLayout | None = None
) -> Grasp:
    """The :class:`Grasp` of ``contacts``, ``G`` computed with array operations (or reused:
    ``G`` does not depend on friction)."""
    if G is None:
        layout = layout or ContactLayout([c.model for c in contacts])
        G = grasp_map(np.array([c.position for c in contacts]), np.array([c.frame for c in contacts]), layout)
        G.setflags(write=False)
    grasp = object.__new__(Grasp)
    grasp.__dict__.update(contacts=contacts, rank_rtol=RANK_RTOL, G=G)
    return grasp


def make_bounds(force_lower: Any, force_upper: Any, J: np.ndarray, g: np.ndarray, effort: np.ndarray) -> Bounds:
    """``Bounds(force_lower, force_upper, J, g, -effort, effort)`` without re-validating what
    the sweep validated (finite ``J`` and ``g``, ``effort >= 0``): the same fields."""
    if not (np.all(np.isfinite(J)) and np.all(np.isfinite(g))):
        return Bounds(force_lower, force_upper, J, g, -effort, effort)
    b = object.__new__(Bounds)
    fields = {}
    for name, value in (("force_lower", force_lower), ("force_upper", force_upper)):
        if value is not None:
            value = np.array(value, dtype=float)
            value.setflags(write=False)
        fields[name] = value
    out = []
    for a in (J, g, -effort, effort):
        if not (isinstance(a, np.ndarray) and a.dtype == float and not a.flags.writeable):
            a = np.array(a, dtype=float)
            a.setflags(write=False)
        out.append(a)
    b.__dict__.update(fields, jacobian=out[0], gravity=out[1], effort_lower=out[2], effort_upper=out[3])
    return b


def with_friction(grasp: Grasp, mu: float) -> Grasp:
    """The same grasp with friction coefficient ``mu`` at every contact (``G`` is shared)."""
    contacts = []
    for c in grasp.contacts:
        d = object.__new__(Contact)
        d.__dict__.update({name: c.__dict__[name] for name in ("position", "normal", "model", "mu_t", "t1", "frame")})
        d.__dict__["mu"] = float(mu)
        contacts.append(d)
    return make_grasp(tuple(contacts), grasp.G)


def hand_jacobian(
    ws: HandWorkspace,
    tips: FingerSet,
    points: np.ndarray,
    contacts: Sequence[Contact],
    layout: ContactLayout | None = None,
) -> np.ndarray:
    """``J (m x n)``: ``R_i^T J_p`` per contact (+ ``n^T J_w`` for soft fingers), the rows of
    :func:`handgrasp.hand.hand_grasp.hand_jacobian`."""
    layout = layout or ContactLayout([c.model for c in contacts])
    J6 = ws.point_jacobians(tips, points)
    F = np.array([c.frame for c in contacts])
    J = np.empty((layout.m, J6.shape[2]))
    J[layout.trans.reshape(-1)] = np.einsum("kba,kbn->kan", F, J6[:, :3]).reshape(-1, J6.shape[2])
    if layout.torsion.size:
        J[layout.torsion] = np.einsum("ka,kan->kn", F[layout.soft, :, 2], J6[layout.soft, 3:])
    return J


# ---------------------------------------------------------------------------------------------
# Many grasps at once


@dataclass(frozen=True, eq=False)
class GraspInputs:
    """What :func:`assemble_batch` needs of one sample: its final joint values, object, the
    contact parameters (models in ``layout``; ``mu``, ``mu_t``, ``t1`` per contact), gravity
    [m/s^2], contact-force box, effort limits [N m] and contact tolerance [m]."""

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
class AssembledGrasp:
    """A sample's grasp: gaps [m] of its fingertips; grasp and bounds (None when a fingertip
    is farther than the contact tolerance)."""

    gaps: np.ndarray
    grasp: Grasp | None
    bounds: Bounds | None


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def assemble_batch(ws: HandWorkspace, tips: FingerSet, inputs: Sequence[GraspInputs]) -> list[AssembledGrasp]:
    """The grasps of many samples at their final postures, what :func:`grasp_at_posture
    <handgrasp.hand.hand_grasp.grasp_at_posture>` builds for each: contacts where the fingertip
    spheres touch the object (positions about its reference point, inward normals, frames),
    ``G``, ``J`` (rows ``R_i^T J_p`` and ``n^T J_w``), ``g(q)`` and the bounds. Pinocchio runs
    once per sample; the geometry and the matrices are computed for all samples together."""
    B, k = len(inputs), len(tips.fingers)
    if B == 0:
        return []
    n = ws.hand.n
    C = np.empty((B, k, 3))
    Jf = np.empty((B, k, 6, n))
    O = np.empty((B, k, 3))
    g = np.empty((B, n))
    oMf = ws.data.oMf
    for b, inp in enumerate(inputs):
        ws.update(inp.values, jacobians=True)
        for i, f in enumerate(tips.frame_ids):
            M = oMf[f]
            O[b, i] = M.translation
            C[b, i] = M.translation if tips.at_origin else M.rotation @ tips.centers[i] + M.translation
            Jf[b, i] = pin.getFrameJacobian(ws.model, ws.data, f, _LWA)
        g[b] = ws.gravity_torques(inp.values, inp.gravity)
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
            D[b], Q[b], N_out[b] = closest_surfaces(inputs[b].object, C[b])
    for b, inp in enumerate(inputs):
        if type(inp.object) is not Sphere:
            D[b], Q[b], N_out[b] = closest_surfaces(inp.object, C[b])
    gaps = D - tips.radii
    tol = np.array([inp.tolerance for inp in inputs])
    touching = np.all(np.abs(gaps) <= tol[:, None], axis=1)
    out: list[AssembledGrasp] = [AssembledGrasp(gaps[b].copy(), None, None) for b in range(B)]
    S = np.flatnonzero(touching)
    if not S.size:
        return out
    # contact frames [t1 t2 n] (the canonical t1 unless one is given), for all contacts at once
    Nin = -N_out[S]
    nn = Nin / np.sqrt(np.einsum("ski,ski->sk", Nin, Nin))[..., None]
    E = _EYE[np.argmin(np.abs(nn), axis=2)]
    given = [(s, i) for s, b in enumerate(S) for i, t in enumerate(inputs[b].t1) if t is not None]
    for s, i in given:
        E[s, i] = inputs[S[s]].t1[i]
    T = E - np.einsum("ski,ski->sk", E, nn)[..., None] * nn
    length = np.sqrt(np.einsum("ski,ski->sk", T, T))
    for s, i in given:
        t1 = inputs[S[s]].t1[i]
        if length[s, i] < 1e-9 * max(1.0, float(np.linalg.norm(t1))):  # type: ignore[arg-type]
            raise InvalidInputError(f"contacts[{i}].t1", list(t1), "must not be parallel to the normal")  # type: ignore[arg-type]
    T = T / length[..., None]
    F = _readonly(np.stack([T, _cross(nn, T), nn], axis=3))  # (s, k, xyz, axis)
    centres = np.array([inputs[b].object.pose.position for b in S])
    P = _readonly(Q[S] - centres[:, None, :])
    nn = _readonly(nn)
    # the hand Jacobian at the contact points: v_p = v_o + w x (p - o)
    Jp = Jf[S, :, :3] - np.einsum("skab,skbn->skan", _skew_rows(Q[S] - O[S]), Jf[S, :, 3:])
    Jw = Jf[S, :, 3:]
    FD = np.swapaxes(F, 2, 3)  # rows t1 t2 n
    M = _cross(P[:, :, None, :], FD)  # p x d
    groups: dict[tuple[str, ...], list[int]] = {}
    for s, b in enumerate(S):
        groups.setdefault(inputs[b].layout.models, []).append(s)
    for models, members in groups.items():
        layout = inputs[S[members[0]]].layout
        idx = np.array(members)
        m = layout.m
        cols = layout.trans.reshape(-1)
        G = np.zeros((idx.size, 6, m))
        G[:, :3, cols] = np.swapaxes(FD[idx].reshape(idx.size, 3 * k, 3), 1, 2)
        G[:, 3:, cols] = np.swapaxes(M[idx].reshape(idx.size, 3 * k, 3), 1, 2)
        normals = nn[idx][:, layout.soft]  # (s, soft, xyz)
        G[:, 3:, layout.torsion] = np.swapaxes(normals, 1, 2)
        J = np.empty((idx.size, m, n))
        J[:, cols] = np.einsum("skba,skbn->skan", F[idx], Jp[idx]).reshape(idx.size, 3 * k, n)
        if layout.torsion.size:
            J[:, layout.torsion] = np.einsum("ska,skan->skn", normals, Jw[idx][:, layout.soft])
        _readonly(G)
        _readonly(J)
        for j, s in enumerate(members):
            b = S[s]
            inp = inputs[b]
            contacts = []
            for i in range(k):
                c = object.__new__(Contact)
                t1 = inp.t1[i]
                if t1 is not None:
                    t1 = _readonly(np.array(t1, dtype=float))
                c.__dict__.update(
                    position=P[s, i],
                    normal=nn[s, i],
                    model=models[i],
                    mu=float(inp.mu[i]),
                    mu_t=None if inp.mu_t[i] is None else float(inp.mu_t[i]),  # type: ignore[arg-type]
                    t1=t1,
                    frame=F[s, i],
                )
                contacts.append(c)
            grasp = make_grasp(tuple(contacts), G[j])
            bounds = make_bounds(inp.force_lower, inp.force_upper, J[j], g[b], inp.effort)
            out[b] = AssembledGrasp(out[b].gaps, grasp, bounds)
    return out
