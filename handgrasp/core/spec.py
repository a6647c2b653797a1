"""A grasp ready to analyze: what a grasp file (plain or hand) turns into."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .grasp import Grasp
from .problems import NO_BOUNDS, Bounds


@dataclass(frozen=True, eq=False)
class GraspSpec:
    """A grasp with its task: wrench [N, N m] (optional), bounds, normal-force weights.

    joint_names: names of the Jacobian's columns (hand grasps); matrices: extra JSON
    output for ``--matrices`` (grasp map, Jacobian, contact points, ...); source: file path;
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
    collisions: tuple[dict[str, Any], ...] | None = None
