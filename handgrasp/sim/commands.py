"""Joint torque commands of a contact wrench: ``tau = J^T x + g(q)`` within the effort limits.

The commanded torques are what the motors of the scene (:func:`~handgrasp.sim.scene.add_motors`)
are given; MuJoCo clips them to the same limits, so a command that exceeds a limit is held at
it, and :class:`TorqueCommand` says which joints were.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core.exceptions import InvalidInputError
from ..hand.hand_grasp import HandGrasp


@dataclass(frozen=True, eq=False)
class TorqueCommand:
    """Joint torques for a contact wrench, model order [N m].

    force: the contact wrench ``x`` they are computed from (handgrasp's contact frames);
    requested: ``J^T x + g(q)``; torques: ``requested`` clipped to the effort bounds;
    clipped: the joints whose request was beyond a bound.
    """

    force: np.ndarray
    requested: np.ndarray
    torques: np.ndarray
    clipped: tuple[str, ...]


def torque_command(grasp: HandGrasp, force: Sequence[float] | np.ndarray) -> TorqueCommand:
    """The joint torques that make the fingers apply ``force`` (``x``, m components, in the
    grasp's contact frames) to the object at the grasp's posture, ``J^T x + g(q)``, clipped to
    the effort bounds [N m]."""
    x = np.array(force, dtype=float)
    m = grasp.jacobian.shape[0]
    if x.shape != (m,) or not np.all(np.isfinite(x)):
        raise InvalidInputError("force", x.tolist(), f"must be {m} finite numbers (the contact wrench x)")
    requested = grasp.jacobian.T @ x + grasp.gravity_torques
    upper = np.asarray(grasp.effort_limits, dtype=float)
    lower = -upper if grasp.effort_lower is None else np.asarray(grasp.effort_lower, dtype=float)
    torques = np.clip(requested, lower, upper)
    names = grasp.joint_names
    clipped = tuple(names[j] for j in np.flatnonzero(torques != requested))
    for a in (x, requested, torques):
        a.setflags(write=False)
    return TorqueCommand(force=x, requested=requested, torques=torques, clipped=clipped)
