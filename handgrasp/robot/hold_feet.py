"""Feet held where they stand while the base moves: the joint values that keep each foot of a
reference posture in place for another base pose (a "base shift").

Point feet (sphere, mesh) keep their frame's origin; sole feet (a box) keep their frame's whole
placement, so the sole stays flat where it was. Damped Gauss-Newton on the actuated joints that
move the feet (the base fixed at its new pose), clipped into the joint limits:

    min_q  sum_i |e_i(q)|^2,   e_i = p_i(q) - p_i*   (and log3(R_i*^T R_i(q)) for a sole)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..core.exceptions import InvalidInputError
from ..hand.objects import Pose
from .model import Robot, RobotPosture

#: Position [m] and orientation [rad] residual under which a foot counts as held.
HOLD_TOLERANCE = 1e-9

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True, eq=False)
class HeldFeet:
    """The posture that holds the feet, the largest residual [m or rad] and the iterations."""

    posture: RobotPosture
    residual: float
    iterations: int


def hold_feet(
    reference: RobotPosture,
    base_pose: Pose,
    links: Sequence[str],
    soles: Sequence[str] = (),
    max_iterations: int = 100,
    damping: float = 1e-10,
    field_name: str = "hold_feet",
) -> HeldFeet:
    """The robot at ``base_pose`` with the feet ``links`` where they are at ``reference``
    (``soles``: those held in full placement). Raises :class:`InvalidInputError` naming the
    feet that cannot be held (out of reach, or only beyond the joint limits)."""
    robot: Robot = reference.robot
    model = robot.model
    data = model.createData()
    targets = [reference.placement(link) for link in links]
    ids = [model.getFrameId(link) for link in links]
    full = [link in soles for link in links]
    values = np.array(reference.values, dtype=float)
    act = robot.actuated_v
    residual = np.inf
    for it in range(max_iterations + 1):
        q = robot.configuration(values, base_pose)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        errors, rows = [], []
        for fid, target, six in zip(ids, targets, full):
            M = data.oMf[fid]
            J = pin.getFrameJacobian(model, data, fid, _LWA)[:, act]
            errors.append(M.translation - target.translation)
            rows.append(J[:3])
            if six:
                errors.append(pin.log3(M.rotation @ target.rotation.T))
                rows.append(J[3:])
        e = np.concatenate(errors)
        residual = float(np.abs(e).max())
        if residual <= HOLD_TOLERANCE or it == max_iterations:
            break
        A = np.vstack(rows)
        step = np.linalg.solve(A.T @ A + damping * np.eye(A.shape[1]), -A.T @ e)
        values = np.clip(values + step, robot.lower_limits, robot.upper_limits)
    if residual > 1e-6:
        worst = []
        for link, fid, target in zip(links, ids, targets):
            d = float(np.linalg.norm(data.oMf[fid].translation - target.translation))
            if d > 1e-6:
                worst.append(f"{link} ({d * 1000:.3g} mm off)")
        raise InvalidInputError(
            field_name,
            list(links),
            f"the feet cannot be held at this base pose: {', '.join(worst) or 'orientation off'} "
            "(out of reach or beyond the joint limits)",
        )
    return HeldFeet(robot.at(dict(zip(robot.joint_names, values)), base_pose, check_limits=False), residual, it)
