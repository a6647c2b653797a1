"""A hand's kinematics reused over many postures: one Pinocchio ``Data`` updated posture after
posture, the fingertips of chosen fingers at once.

:class:`HandKinematics` is :class:`~handgrasp.hand.model.HandPosture`'s computation without its
per-posture costs (``Hand.at`` builds a new ``Data`` and runs three passes; ``gravity_torques``
copies the model on every call): ``update`` runs ``computeJointJacobians`` (or
``forwardKinematics``) and ``updateFramePlacements`` once per posture on a reused ``Data``, and
the gravity torques use a model kept per gravity vector. :class:`FingerSet` holds what the
queries need of a few fingers: tip frames, sphere radii and centres, the joints that move them.
The contact IK (:func:`handgrasp.hand.contact_ik.contact_ik`) and the grasps of many postures
(:func:`handgrasp.hand.hand_grasp.grasps_at_postures`) run on them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..core.vectors import skew
from .model import Hand

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def shift_jacobians(frame_jacobians: np.ndarray, points: np.ndarray, origins: np.ndarray) -> np.ndarray:
    """Jacobians ``(..., 6, n)`` of ``points (..., 3)`` taken as fixed on the links whose frames
    (origins ``(..., 3)``) have the Jacobians ``frame_jacobians (..., 6, n)`` (LOCAL_WORLD_ALIGNED):
    ``v_p = v_o + w x (p - o)``; angular rows unchanged."""
    J = np.array(frame_jacobians, dtype=float)
    J[..., :3, :] -= np.einsum("...ab,...bn->...an", skew(points - origins), J[..., 3:, :])
    return J


class FingerSet:
    """Fingers of a hand in a fixed order: their names, tip frames (names and ids), sphere
    radii ``(k,)`` [m] and centres (tip frame) [m], and the joints that move them (``movable``,
    a mask over the model's joints; ``movable_index`` their indices)."""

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

    def __len__(self) -> int:
        return len(self.fingers)


class HandKinematics:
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

    def fingers(self, fingers: Sequence[str]) -> FingerSet:
        return FingerSet(self.hand, fingers)

    def config(self, values: np.ndarray) -> np.ndarray:
        """Pinocchio's ``q`` of joint values (``Hand.config``)."""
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

    def origins(self, tips: FingerSet) -> np.ndarray:
        """The tip frames' origins ``(k, 3)`` [m], base frame."""
        return np.array([self.data.oMf[f].translation for f in tips.frame_ids])

    def centers(self, tips: FingerSet) -> np.ndarray:
        """Fingertip sphere centres ``(k, 3)`` [m], base frame."""
        oMf = self.data.oMf
        if tips.at_origin:
            return np.array([oMf[f].translation for f in tips.frame_ids])
        return np.array([oMf[f].rotation @ c + oMf[f].translation for f, c in zip(tips.frame_ids, tips.centers)])

    def tip_state(self, tips: FingerSet, origins: np.ndarray, centers: np.ndarray, jacobians: np.ndarray) -> None:
        """:meth:`origins`, :meth:`centers` and :meth:`frame_jacobians` written into the given
        arrays ``(k, 3)``, ``(k, 3)``, ``(k, 6, n)`` (rows of bigger arrays, for many postures)."""
        assert self._jacobians, "update(values, jacobians=True) first"
        oMf = self.data.oMf
        for i, f in enumerate(tips.frame_ids):
            M = oMf[f]
            origins[i] = M.translation
            centers[i] = M.translation if tips.at_origin else M.rotation @ tips.centers[i] + M.translation
            jacobians[i] = pin.getFrameJacobian(self.model, self.data, f, _LWA)

    def frame_jacobians(self, tips: FingerSet) -> np.ndarray:
        """``(k, 6, n)``: the tip frames' Jacobians, LOCAL_WORLD_ALIGNED (linear; angular)."""
        assert self._jacobians, "update(values, jacobians=True) first"
        return np.array([pin.getFrameJacobian(self.model, self.data, f, _LWA) for f in tips.frame_ids])

    def center_jacobians(self, tips: FingerSet, centers: np.ndarray) -> np.ndarray:
        """``(k, 3, n)``: the translational Jacobians of the fingertip centres."""
        if not tips.at_origin:
            return self.point_jacobians(tips, centers)[:, :3]
        assert self._jacobians, "update(values, jacobians=True) first"
        return np.array([pin.getFrameJacobian(self.model, self.data, f, _LWA)[:3] for f in tips.frame_ids])

    def point_jacobians(self, tips: FingerSet, points: np.ndarray) -> np.ndarray:
        """``(k, 6, n)``: for each tip, the Jacobian of ``points[i]`` taken as fixed on the tip's
        link (linear rows 0-2, angular rows 3-5, base-frame axes), as ``HandPosture.point_jacobian``."""
        return shift_jacobians(self.frame_jacobians(tips), points, self.origins(tips))

    def gravity_torques(self, values: np.ndarray, gravity: np.ndarray) -> np.ndarray:
        """``g(q)`` [N m] under ``gravity`` [m/s^2] (base frame), as ``HandPosture.gravity_torques``."""
        key = (float(gravity[0]), float(gravity[1]), float(gravity[2]))
        if key not in self._gravity:
            model = pin.Model(self.model)
            model.gravity = pin.Motion(np.array(key), np.zeros(3))
            self._gravity[key] = (model, model.createData())
        model, data = self._gravity[key]
        return pin.computeGeneralizedGravity(model, data, self.config(values)).copy()
