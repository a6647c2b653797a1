"""A simulated motion as a Meshcat animation (the viz extra): the hand's links and the object
through the recorded frames, handgrasp's commanded contact forces on the first frame and
MuJoCo's on the last (both at the grasp's contacts)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from ..hand.hand_grasp import HandGrasp
from .result import SimulationResult

#: At most this many frames go into the page (the recording is thinned evenly).
MAX_FRAMES = 200


def _pose(position: np.ndarray, wxyz: np.ndarray) -> np.ndarray:
    """4 x 4 pose from a position and MuJoCo's quaternion ``(w, x, y, z)``."""
    w, x, y, z = (float(v) for v in np.asarray(wxyz) / np.linalg.norm(wxyz))
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = position
    return T


def animate_simulation(
    grasp: HandGrasp,
    result: SimulationResult,
    *,
    title: str = "simulation",
    html: str | os.PathLike[str] | None = None,
    slowdown: float = 2.0,
) -> Any:
    """A :class:`~handgrasp.viz.meshcat_view.GraspView` playing ``result``'s motion ``slowdown``
    times slower than real time; ``html`` writes it as one offline page."""
    from ..viz.meshcat_view import animate_postures

    traj = result.trajectory
    F = traj.times.size
    idx = np.unique(np.linspace(0, F - 1, min(F, MAX_FRAMES)).round().astype(int))
    step = float(np.mean(np.diff(traj.times[idx]))) if idx.size > 1 else 1.0
    poses = [_pose(traj.object_positions[i], traj.object_quaternions[i]) for i in idx]
    simulated = np.concatenate([c.simulated for c in result.contacts])
    grasps: list[Any] = [None] * idx.size
    forces: list[Any] = [None] * idx.size
    grasps[0], forces[0] = grasp, result.command.force
    if idx.size > 1:
        grasps[-1], forces[-1] = grasp, simulated
    words = f"{result.outcome}, drift {result.drift * 1e3:.3g} mm in {result.duration:g} s"
    return animate_postures(
        grasp.posture.hand,
        [traj.joints[i] for i in idx],
        forces,
        grasps=grasps,
        obj=grasp.object,
        fps=1.0 / (step * slowdown),
        title=f"{title}: {words} (first frame: handgrasp's forces; last: MuJoCo's)",
        html=html,
        object_poses=poses,
    )
