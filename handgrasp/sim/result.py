"""What a simulation reports: whether the object stays, how far it moves, the contact forces
MuJoCo finds next to handgrasp's, and the contacts handgrasp does not model."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .commands import TorqueCommand

#: Outcomes: the object stays within the tolerance; it moves beyond it with a grasp contact
#: still touching; no grasp contact touches it at the end.
HELD, SLIPPED, DROPPED = "held", "slipped", "dropped"
#: How the drift evolves (:meth:`Trajectory.growth`): it stops; it grows at a steady rate (a
#: neutral equilibrium, or creep); it grows ever faster (growing motion about the equilibrium, or a fall).
STEADY, CREEPING, ACCELERATING = "steady", "creeping", "accelerating"
#: Drift increments below this over a quarter of the run count as none [m].
STILL = 1e-5
#: The drift grows faster when its last quarter's increment exceeds the one before by this factor.
FASTER = 1.2


@dataclass(frozen=True, eq=False)
class ContactReading:
    """One grasp contact at the end of a simulation, in handgrasp's contact frame ``[t1 t2 n]``
    of the grasp (the initial one): finger, model; force: the wrench ``x`` handgrasp commanded
    (the optimal forces, or the one given); simulated: the wrench MuJoCo's contact applies to the
    object (zeros when not touching); touching: whether MuJoCo has the contact at the end."""

    finger: str
    model: str
    force: np.ndarray
    simulated: np.ndarray
    touching: bool

    def to_json(self) -> dict[str, Any]:
        return {
            "finger": self.finger,
            "model": self.model,
            "handgrasp": self.force.tolist(),
            "mujoco": self.simulated.tolist(),
            "touching": self.touching,
        }


@dataclass(frozen=True)
class UnmodeledContact:
    """A contact with the object that handgrasp's grasp does not have: the hand's body
    (link) that touched, when it first did [s], and its largest normal force [N]."""

    body: str
    first_time: float
    max_normal_force: float

    def to_json(self) -> dict[str, Any]:
        return {"body": self.body, "first_time": self.first_time, "max_normal_force": self.max_normal_force}


@dataclass(frozen=True, eq=False)
class Trajectory:
    """The recorded motion: times [s] (F,), hand joint values (F, n) in model order, object
    positions (F, 3) [m] and orientations (F, 4) (MuJoCo's ``w, x, y, z``) of its frame, and
    the distance of its reference point from where it started (F,) [m]."""

    times: np.ndarray
    joints: np.ndarray
    object_positions: np.ndarray
    object_quaternions: np.ndarray
    drift: np.ndarray

    def drift_rate(self) -> float:
        """The least-squares slope of the drift over the second half of the run [m/s]: near zero
        for an object at rest, positive while it creeps or falls."""
        half = self.times >= self.times[-1] / 2
        t, d = self.times[half], self.drift[half]
        if t.size < 2 or np.ptp(t) == 0:
            return 0.0
        return float(np.polyfit(t, d, 1)[0])

    def growth(self) -> str:
        """How the drift grows (:data:`STEADY`, :data:`CREEPING`, :data:`ACCELERATING`): the
        increments of the drift over the last two quarters of the run: both below
        :data:`STILL`: steady; the last more than :data:`FASTER` times the one before: accelerating
        (a uniformly accelerated fall from rest gives 7/5, a steady rate 1)."""
        t, d = self.times, self.drift
        if t.size < 5:
            return STEADY
        d2, d3, d4 = np.interp([t[-1] / 2, 3 * t[-1] / 4, t[-1]], t, d)
        a, b = d3 - d2, d4 - d3
        if abs(a) < STILL and abs(b) < STILL:
            return STEADY
        return ACCELERATING if b > FASTER * max(a, STILL) else CREEPING


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A MuJoCo simulation of a hand grasp under constant joint torques.

    holds: the object's reference point stayed within ``tolerance`` [m] of where it started
    for the whole run; outcome: ``held``, ``slipped`` (moved beyond the tolerance, a grasp
    contact still touching) or ``dropped`` (none touching at the end); drift: the reference
    point's distance from its start at the end [m]; max_drift: its largest [m]; rotation: the
    object's rotation from its start at the end [rad]; drift_rate: slope of the drift over the
    second half [m/s]; growth: :meth:`Trajectory.growth`; duration: simulated time [s]
    (shorter than asked when the run stopped once the object was far away: ``stopped_early``);
    timestep [s]; command: the torques;
    disturbance: the wrench applied to the object on top of the document's task [N, N m]
    (about its reference point, base frame); contacts: :class:`ContactReading` per grasp
    contact; unmodeled: :class:`UnmodeledContact` per other body that touched the object;
    trajectory: the recorded motion.
    """

    holds: bool
    outcome: str
    tolerance: float
    drift: float
    max_drift: float
    rotation: float
    drift_rate: float
    growth: str
    duration: float
    timestep: float
    stopped_early: bool
    command: TorqueCommand
    disturbance: np.ndarray
    contacts: tuple[ContactReading, ...]
    unmodeled: tuple[UnmodeledContact, ...]
    trajectory: Trajectory = field(repr=False)

    def to_json(self) -> dict[str, Any]:
        return {
            "holds": self.holds,
            "outcome": self.outcome,
            "tolerance": self.tolerance,
            "drift": self.drift,
            "max_drift": self.max_drift,
            "rotation": self.rotation,
            "drift_rate": self.drift_rate,
            "growth": self.growth,
            "duration": self.duration,
            "timestep": self.timestep,
            "stopped_early": self.stopped_early,
            "disturbance": self.disturbance.tolist(),
            "torques": {
                "commanded": self.command.torques.tolist(),
                "requested": self.command.requested.tolist(),
                "clipped": list(self.command.clipped),
            },
            "contacts": [c.to_json() for c in self.contacts],
            "unmodeled_contacts": [u.to_json() for u in self.unmodeled],
        }


def format_simulation(result: SimulationResult, title: str = "") -> str:
    """A readable report of a :class:`SimulationResult`."""
    lines = [f"{title}  (MuJoCo, {result.duration:g} s at {result.timestep * 1e3:g} ms)".strip()]
    verdict = "yes" if result.holds else "no"
    lines.append(
        f"  holds         : {verdict:3}  ({result.outcome}; drift {result.drift * 1e3:.3g} mm at the end, "
        f"{result.max_drift * 1e3:.3g} mm at most, tolerance {result.tolerance * 1e3:g} mm; "
        f"rotation {math.degrees(result.rotation):.3g} deg; drift {result.growth}, {result.drift_rate * 1e3:.3g} mm/s "
        "over the second half)"
    )
    if result.stopped_early:
        lines.append("  stopped early : the object was far from the grasp")
    if result.command.clipped:
        lines.append("  clipped       : " + ", ".join(result.command.clipped) + " (torque held at the limit)")
    if np.any(result.disturbance):
        lines.append("  disturbance   : [" + ", ".join(f"{v:.4g}" for v in result.disturbance) + "]")
    lines.append("  contact forces at the end (handgrasp's contact frames: t1, t2, n[, torsion]):")
    for c in result.contacts:
        hg = " ".join(f"{v:9.4g}" for v in c.force)
        mj = " ".join(f"{v:9.4g}" for v in c.simulated)
        touch = "" if c.touching else "  (not touching)"
        lines.append(f"    {c.finger:8s} {c.model}  handgrasp {hg}")
        lines.append(f"    {'':8s} {'':4s}  MuJoCo    {mj}{touch}")
    if result.unmodeled:
        pairs = ", ".join(
            f"{u.body} (from {u.first_time:.3g} s, up to {u.max_normal_force:.3g} N)" for u in result.unmodeled
        )
        lines.append(f"  unmodeled contacts: {pairs}")
    else:
        lines.append("  unmodeled contacts: none")
    return "\n".join(lines)
