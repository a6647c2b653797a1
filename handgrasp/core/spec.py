"""A grasp ready to analyze: what a grasp file (plain or hand) turns into."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .grasp import Grasp
from .problems import NO_BOUNDS, Bounds


@dataclass(frozen=True, eq=False)
class PayloadTask:
    """The payload question of a hand grasp: the largest object mass ``s`` [kg] such that
    ``base + s * direction`` can be applied within the cones and the bounds.

    direction: the wrench holding 1 kg of the object against gravity (``(-g, -c x g)``, ``c``
    the centre of mass from the reference point) [N/kg, N m/kg]; base: the rest of the task
    wrench (``wrench - external_wrench``, without the object's weight) [N, N m]; gravity:
    ``|g|`` [m/s^2]; joints and fingers name the Jacobian's columns and the contacts; note:
    a warning printed with the payload (e.g. effort limits that are a URDF's placeholders).
    """

    direction: np.ndarray
    base: np.ndarray
    gravity: float
    joints: tuple[str, ...]
    fingers: tuple[str, ...]
    note: str = ""


@dataclass(frozen=True, eq=False)
class GraspSpec:
    """A grasp with its task: wrench [N, N m] (optional), bounds, normal-force weights.

    joint_names: names of the Jacobian's columns (hand grasps); matrices: extra JSON
    output for ``--matrices`` (grasp map, Jacobian, contact points, ...); source: file path;
    payload: the payload question of a hand grasp (:class:`PayloadTask`; None for plain grasps);
    collisions: for hand grasps, the hand's links closer than 1 mm to the object or to each
    other, each ``{link, other, depth}`` with depth [m] positive inside (None: not checked,
    as for plain grasps).
    """

    grasp: Grasp
    wrench: np.ndarray | None = None
    bounds: Bounds = field(default=NO_BOUNDS)
    weights: np.ndarray | None = None
    joint_names: tuple[str, ...] | None = None
    matrices: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    description: str = ""
    payload: PayloadTask | None = None
    collisions: tuple[dict[str, Any], ...] | None = None
