"""The simulation loop: constant joint torques on a hand grasp in MuJoCo, and what came of it.

The object feels gravity (the scene's), the document's task wrench apart from its weight
(``wrench`` and ``external_wrench`` of the document: whatever the fingers must apply besides
holding the object against gravity acts on the object as an external wrench), and an optional
disturbance. The motors apply the commanded torques (:mod:`handgrasp.sim.commands`) throughout.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..core.exceptions import InvalidInputError
from ..hand.hand_grasp import HandGrasp
from .commands import TorqueCommand, torque_command
from .contact_model import in_contact_frame, wrench_on_object
from .result import DROPPED, HELD, SLIPPED, ContactReading, SimulationResult, Trajectory, UnmodeledContact
from .scene import Scene, SceneOptions, build_scene, mujoco

#: The object counts as held while its reference point stays this close to its start [m].
DEFAULT_TOLERANCE = 2e-3
#: Simulated time of ``handgrasp simulate`` [s]; how often the motion is recorded [1/s].
DEFAULT_DURATION = 2.0
RECORD_RATE = 200.0
#: The run stops once the object is this far from its start [m] (it has left the hand).
FAR_AWAY = 0.05


def _vector(name: str, value: Any, n: int) -> np.ndarray:
    try:
        v = np.array(value, dtype=float).reshape(n)
    except (TypeError, ValueError) as err:
        raise InvalidInputError(name, value, f"must be {n} numbers") from err
    if not np.all(np.isfinite(v)):
        raise InvalidInputError(name, value, "must be finite")
    return v


def external_wrench(grasp: HandGrasp) -> np.ndarray:
    """The wrench on the object [N, N m] (about its reference point, base frame) that the
    document's task puts there besides gravity: ``-(F - F_weight)``, with ``F`` the task wrench
    the fingers must apply and ``F_weight`` what holds the object's weight."""
    if grasp.wrench is None:
        return np.zeros(6)
    return -(np.asarray(grasp.wrench, dtype=float) - grasp.object.holding_wrench(grasp.gravity))


def _angle(q0: np.ndarray, q1: np.ndarray) -> float:
    """The rotation angle between two unit quaternions [rad]."""
    return 2.0 * math.acos(min(1.0, abs(float(np.dot(q0, q1)))))


def _read_contacts(scene: Scene, data: Any) -> tuple[list[np.ndarray], list[bool], list[tuple[str, float]]]:
    """Per grasp contact the wrench MuJoCo's contacts apply to the object (force and torque,
    base frame, stacked 6) and whether any touches; the other contacts with the object
    (body name, normal force [N])."""
    model = scene.model
    k = len(scene.pair_geoms)
    wrenches = [np.zeros(6) for _ in range(k)]
    touching = [False] * k
    others: list[tuple[str, float]] = []
    index = {g: i for i, g in enumerate(scene.pair_geoms)}
    f6 = np.zeros(6)
    for c in range(data.ncon):
        contact = data.contact[c]
        g1, g2 = int(contact.geom1), int(contact.geom2)
        if scene.object_geom not in (g1, g2):
            continue
        other = g1 if g2 == scene.object_geom else g2
        mujoco.mj_contactForce(model, data, c, f6)
        if other in index:
            force, torque = wrench_on_object(contact.frame, f6, g2 == scene.object_geom)
            i = index[other]
            wrenches[i][:3] += force
            wrenches[i][3:] += torque
            touching[i] = True
        else:
            others.append((scene.body_name(other), float(f6[0])))
    return wrenches, touching, others


def simulate(
    scene: Scene,
    command: TorqueCommand,
    duration: float = DEFAULT_DURATION,
    *,
    disturbance: Sequence[float] | np.ndarray | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
) -> SimulationResult:
    """Simulate ``scene`` for ``duration`` [s] with the motors at ``command``'s torques, the
    object under gravity, the task's external wrench (:func:`external_wrench`) and
    ``disturbance`` (6 numbers [N, N m], about the object's reference point, base frame),
    starting at rest at the grasp. Stops early once the object is :data:`FAR_AWAY`."""
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise InvalidInputError("duration", duration, "must be a finite number > 0 [s]")
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
        raise InvalidInputError("tolerance", tolerance, "must be a finite number > 0 [m]")
    push = np.zeros(6) if disturbance is None else _vector("disturbance", disturbance, 6)
    model = scene.model
    grasp = scene.grasp
    data = scene.initial_state()
    data.ctrl[scene.actuators] = command.torques
    applied = external_wrench(grasp) + push  # about the reference point
    com_local = np.asarray(grasp.object.center_of_mass, dtype=float)
    dt = float(model.opt.timestep)
    total = max(1, round(duration / dt))
    chunk = max(1, round(1.0 / (RECORD_RATE * dt)))
    qadr = scene.object_qpos
    p0 = data.qpos[qadr : qadr + 3].copy()
    q0 = data.qpos[qadr + 3 : qadr + 7].copy()
    times, joints, positions, quats = [0.0], [data.qpos[scene.joint_qpos].copy()], [p0.copy()], [q0.copy()]
    unmodeled: dict[str, list[float]] = {}
    rot = np.zeros(9)
    steps = 0
    stopped = False
    while steps < total:
        mujoco.mju_quat2Mat(rot, data.qpos[qadr + 3 : qadr + 7])
        offset = rot.reshape(3, 3) @ com_local  # the centre of mass from the reference point
        data.xfrc_applied[scene.object_body, :3] = applied[:3]
        data.xfrc_applied[scene.object_body, 3:] = applied[3:] - np.cross(offset, applied[:3])
        n = min(chunk, total - steps)
        mujoco.mj_step(model, data, nstep=n)
        steps += n
        t = steps * dt
        times.append(t)
        joints.append(data.qpos[scene.joint_qpos].copy())
        positions.append(data.qpos[qadr : qadr + 3].copy())
        quats.append(data.qpos[qadr + 3 : qadr + 7].copy())
        for body, fn in _read_contacts(scene, data)[2]:
            entry = unmodeled.setdefault(body, [t, 0.0])
            entry[1] = max(entry[1], fn)
        if not np.all(np.isfinite(data.qpos)):
            raise InvalidInputError("timestep", dt, "the simulation diverged; try a smaller time step")
        if np.linalg.norm(positions[-1] - p0) > FAR_AWAY:
            stopped = steps < total
            break
    P = np.array(positions)
    drift = np.linalg.norm(P - p0, axis=1)
    trajectory = Trajectory(np.array(times), np.array(joints), P, np.array(quats), drift)
    wrenches, touching, _ = _read_contacts(scene, data)
    readings = []
    x_split = grasp.grasp.split(command.force)
    for i, (fc, c) in enumerate(zip(grasp.finger_contacts, grasp.grasp.contacts)):
        x_mj = in_contact_frame(c.frame, wrenches[i][:3], wrenches[i][3:], c.dim)
        readings.append(ContactReading(fc.finger, fc.model, np.asarray(x_split[i], dtype=float), x_mj, touching[i]))
    max_drift = float(drift.max())
    holds = max_drift <= tolerance
    outcome = HELD if holds else (SLIPPED if any(touching) else DROPPED)
    return SimulationResult(
        holds=holds,
        outcome=outcome,
        tolerance=float(tolerance),
        drift=float(drift[-1]),
        max_drift=max_drift,
        rotation=_angle(q0, quats[-1]),
        drift_rate=trajectory.drift_rate(),
        growth=trajectory.growth(),
        duration=float(times[-1]),
        timestep=dt,
        stopped_early=stopped,
        command=command,
        disturbance=push,
        contacts=tuple(readings),
        unmodeled=tuple(UnmodeledContact(b, v[0], v[1]) for b, v in unmodeled.items()),
        trajectory=trajectory,
    )


def simulate_grasp(
    grasp: HandGrasp,
    force: Sequence[float] | np.ndarray,
    duration: float = DEFAULT_DURATION,
    *,
    options: SceneOptions | None = None,
    disturbance: Sequence[float] | np.ndarray | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
) -> SimulationResult:
    """Build the scene of ``grasp`` (:func:`~handgrasp.sim.scene.build_scene`) and simulate it
    with the torques of the contact wrench ``force`` (:func:`~handgrasp.sim.commands.torque_command`)."""
    scene = build_scene(grasp, options)
    return simulate(scene, torque_command(grasp, force), duration, disturbance=disturbance, tolerance=tolerance)
