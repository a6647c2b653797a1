"""A floating-base robot: a URDF in Pinocchio with a free-flyer root, its feet, limits, postures.

A :class:`Robot` is built from a URDF file (and optionally an SRDF, whose ``group_state``
postures Pinocchio reads with ``loadReferenceConfigurations``) or from a known name
(:data:`KNOWN_ROBOTS`: robots of example-robot-data). The world frame is Pinocchio's: the
base's pose in it is part of the posture (position [m] and a quaternion ``x, y, z, w``).

Joint values are given by joint name, for the *actuated* joints (every joint but the root);
:attr:`Robot.joint_names` is their order (Pinocchio's), the order of the Jacobian's columns
and of the joint torques. ``robot.at(posture, base_pose)`` returns a frozen
:class:`RobotPosture` whose kinematics are computed and whose configuration ``q`` is a
read-only copy, as :class:`~handgrasp.hand.model.HandPosture` is for a hand.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pinocchio as pin

from ..core.exceptions import InvalidInputError
from ..hand.kinematics import shift_jacobians
from ..hand.model import (
    LIMIT_TOLERANCE,
    example_robot_data_dir,
    joint_values,
    override_efforts,
    read_urdf,
    read_urdf_outline,
)
from ..hand.objects import Pose

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class RobotDescription:
    """A robot handgrasp knows by name.

    urdf, srdf: paths inside example-robot-data's share folder; feet: foot name -> link;
    posture: the SRDF state a stance takes by default; note: printed with its answers
    (e.g. effort limits that are a URDF's placeholders).
    """

    name: str
    urdf: str
    srdf: str | None
    feet: Mapping[str, str]
    posture: str | None
    note: str = ""


_QUADRUPED_FEET = {"FL": "FL_foot", "FR": "FR_foot", "RL": "RL_foot", "RR": "RR_foot"}

KNOWN_ROBOTS: Mapping[str, RobotDescription] = MappingProxyType(
    {
        "go2": RobotDescription(
            "go2", "robots/go2_description/urdf/go2.urdf", "robots/go2_description/srdf/go2.srdf",
            _QUADRUPED_FEET, "standing",
        ),
        "a1": RobotDescription(
            "a1", "robots/a1_description/urdf/a1.urdf", "robots/a1_description/srdf/a1.srdf",
            _QUADRUPED_FEET, "standing",
        ),
        "go1": RobotDescription(
            "go1", "robots/go1_description/urdf/go1.urdf", "robots/go1_description/srdf/go1.srdf",
            _QUADRUPED_FEET, "standing",
        ),
        "solo12": RobotDescription(
            "solo12", "robots/solo_description/robots/solo12.urdf", "robots/solo_description/srdf/solo.srdf",
            {"FL": "FL_FOOT", "FR": "FR_FOOT", "HL": "HL_FOOT", "HR": "HR_FOOT"}, "standing",
            note="effort limits are the Solo-12 URDF's (1000 N m), a placeholder far above its motors': "
            "set effort_limits to your robot's values",
        ),
        "anymal_c": RobotDescription(
            "anymal_c", "robots/anymal_c_simple_description/urdf/anymal.urdf",
            "robots/anymal_c_simple_description/srdf/anymal.srdf",
            {"LF": "LF_FOOT", "RF": "RF_FOOT", "LH": "LH_FOOT", "RH": "RH_FOOT"}, "standing",
        ),
        "talos": RobotDescription(
            "talos", "robots/talos_data/robots/talos_reduced_box.urdf", "robots/talos_data/srdf/talos.srdf",
            {"left": "left_sole_link", "right": "right_sole_link"}, "half_sitting",
        ),
    }
)  # fmt: skip


@dataclass(frozen=True)
class Foot:
    """A foot: a name and the link whose collision geometry touches the ground."""

    name: str
    link: str


class Robot:
    """A floating-base (or fixed-base) robot: Pinocchio model, feet, joint limits, SRDF postures.

    urdf: URDF file; package_dirs: folders ``package://`` URIs resolve against; srdf: SRDF
    file whose ``group_state`` postures become :attr:`reference_postures`; feet: foot name ->
    link (None: none named, any link may touch); floating: free-flyer root joint (False: the
    URDF's root is fixed in the world); effort_limits: overrides [N m] (a number, a mapping by
    joint name, or a vector in model order); note: a remark printed with the answers.

    Effort limits come from the URDF's ``<limit effort>``; zero or missing means none (inf).
    """

    def __init__(
        self,
        urdf: str | Path,
        package_dirs: Sequence[str | Path] = (),
        srdf: str | Path | None = None,
        feet: Mapping[str, str] | None = None,
        floating: bool = True,
        effort_limits: object = None,
        name: str | None = None,
        default_posture: str | None = None,
        note: str = "",
    ) -> None:
        path = Path(urdf).expanduser()
        self.urdf_path = path.resolve() if path.exists() else path
        self.package_dirs = tuple(Path(p).expanduser().resolve() for p in package_dirs)
        self.outline = read_urdf_outline(self.urdf_path, "robot.urdf")
        try:
            if floating:
                model = pin.buildModelFromUrdf(str(self.urdf_path), pin.JointModelFreeFlyer())
            else:
                model = pin.buildModelFromUrdf(str(self.urdf_path))
        except (ValueError, RuntimeError) as err:
            read_urdf(self.urdf_path, self.package_dirs, "robot.urdf")  # urdfdom prints its reason: yourdfpy names it
            raise InvalidInputError("robot.urdf", str(self.urdf_path), f"Pinocchio cannot build it: {err}") from err
        self.model: pin.Model = model
        self.floating = bool(floating)
        self.name = name or model.name
        self.note = note
        first = 2 if self.floating else 1
        for j in range(first, model.njoints):
            if model.joints[j].nv != 1:
                raise InvalidInputError(
                    "robot.urdf", str(self.urdf_path),
                    f"joint {model.names[j]!r} ({model.joints[j].shortname()}) is not a 1-DoF joint",
                )  # fmt: skip
        self._first_joint = first
        self.joint_names: tuple[str, ...] = tuple(model.names[first:])
        self._joint_index = {j: i for i, j in enumerate(self.joint_names)}
        #: columns of the actuated joints in ``v`` (after the 6 base columns of a floating robot)
        self.actuated_v = np.array([model.joints[j].idx_v for j in range(first, model.njoints)], dtype=int)
        effort = np.array([model.effortLimit[i] for i in self.actuated_v], dtype=float)
        effort[(effort <= 0.0) | (effort > 1e300)] = np.inf
        if effort_limits is not None:
            effort = override_efforts(effort, effort_limits, self.joint_names)
        effort.setflags(write=False)
        self.effort_limits: np.ndarray = effort
        lower = np.array([model.lowerPositionLimit[model.joints[j].idx_q] for j in range(first, model.njoints)])
        upper = np.array([model.upperPositionLimit[model.joints[j].idx_q] for j in range(first, model.njoints)])
        continuous = [model.joints[j].nq == 2 for j in range(first, model.njoints)]
        lower[np.array(continuous, dtype=bool) | (lower < -1e300)] = -np.inf
        upper[np.array(continuous, dtype=bool) | (upper > 1e300)] = np.inf
        for a in (lower, upper):
            a.setflags(write=False)
        self.lower_limits, self.upper_limits = lower, upper
        self.srdf_path = None if srdf is None else Path(srdf).expanduser().resolve()
        postures: dict[str, np.ndarray] = {}
        if self.srdf_path is not None:
            if not self.srdf_path.is_file():
                raise InvalidInputError("robot.srdf", str(self.srdf_path), "SRDF file not found")
            pin.loadReferenceConfigurations(model, str(self.srdf_path), False)
            for entry in model.referenceConfigurations:
                q = np.array(entry.data(), dtype=float)
                q.setflags(write=False)
                postures[str(entry.key())] = q
        self.reference_postures: Mapping[str, np.ndarray] = MappingProxyType(postures)
        if default_posture is not None and default_posture not in postures:
            raise InvalidInputError("robot.posture", default_posture, f"not a state of the SRDF: {', '.join(postures)}")
        self.default_posture = default_posture
        feet = dict(feet or {})
        for foot, link in feet.items():
            self.check_link(link, f"robot.feet.{foot}")
        self.feet: Mapping[str, Foot] = MappingProxyType({f: Foot(f, link) for f, link in feet.items()})

    # -- construction -------------------------------------------------------------------------

    @classmethod
    def from_name(cls, name: str, **overrides: Any) -> Robot:
        """A known robot (:data:`KNOWN_ROBOTS`), e.g. ``Robot.from_name("go2")``."""
        if name not in KNOWN_ROBOTS:
            raise InvalidInputError("robot", name, f"unknown robot; known robots: {', '.join(KNOWN_ROBOTS)}")
        d = KNOWN_ROBOTS[name]
        share = example_robot_data_dir()
        options: dict[str, Any] = {
            "srdf": None if d.srdf is None else share / d.srdf,
            "feet": d.feet,
            "name": name,
            "default_posture": d.posture,
            "note": d.note,
        }
        options.update(overrides)
        return cls(share / d.urdf, (share.parent,), **options)

    # -- names --------------------------------------------------------------------------------

    def __repr__(self) -> str:
        kind = "floating" if self.floating else "fixed"
        return f"Robot({self.name!r}, {kind} base, {self.n} joints, feet {list(self.feet)})"

    @property
    def n(self) -> int:
        """Number of actuated joints."""
        return len(self.joint_names)

    @cached_property
    def urdf(self) -> Any:
        """The yourdfpy model (no meshes loaded; read on first use: the feet's shapes)."""
        return read_urdf(self.urdf_path, self.package_dirs, "robot.urdf")

    @cached_property
    def frame_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.model.frames)

    @cached_property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(pin.computeTotalMass(self.model))

    @cached_property
    def root_link(self) -> str:
        """The URDF's root link: the floating base (or the fixed mount)."""
        bodies = [f for f in self.model.frames if f.type == pin.FrameType.BODY]
        return str(bodies[0].name)

    def check_link(self, link: object, field_name: str = "link") -> str:
        """``link`` if the model has a frame of that name; else an error listing the links."""
        if not isinstance(link, str) or not self.model.existFrame(link):
            links = ", ".join(self.outline.links)
            raise InvalidInputError(field_name, link, f"unknown link; links of this robot: {links}")
        return link

    def foot(self, name: str, field_name: str = "foot") -> Foot:
        """The foot called ``name``, or any link of that name (a foot named after itself)."""
        if name in self.feet:
            return self.feet[name]
        for f in self.feet.values():
            if f.link == name:
                return f
        if isinstance(name, str) and self.model.existFrame(name):
            return Foot(name, name)
        feet = ", ".join(f"{k} ({f.link})" for k, f in self.feet.items())
        raise InvalidInputError(field_name, name, f"unknown foot or link; feet of this robot: {feet or 'none'}")

    def joint_index(self, joint: str, field_name: str = "joint") -> int:
        try:
            return self._joint_index[joint]
        except KeyError:
            raise InvalidInputError(
                field_name, joint, f"unknown joint; joints: {', '.join(self.joint_names)}"
            ) from None

    def with_limits(self, effort_limits: object = None) -> Robot:
        """A copy with effort limits overridden [N m] (same model)."""
        other = object.__new__(Robot)
        other.__dict__.update(self.__dict__)
        if effort_limits is not None:
            effort = override_efforts(self.effort_limits, effort_limits, self.joint_names)
            effort.setflags(write=False)
            other.effort_limits = effort
        return other

    # -- postures -----------------------------------------------------------------------------

    def reference(self, state: str, field_name: str = "posture") -> np.ndarray:
        """The SRDF state ``state`` as a configuration ``q``."""
        if state not in self.reference_postures:
            states = ", ".join(self.reference_postures) or "none (no SRDF)"
            raise InvalidInputError(field_name, state, f"unknown SRDF state; states of this robot: {states}")
        return self.reference_postures[state].copy()

    def joint_values_of(self, q: np.ndarray) -> np.ndarray:
        """One value per actuated joint (model order) of a configuration ``q`` [rad or m]."""
        out = np.empty(self.n)
        for i, j in enumerate(range(self._first_joint, self.model.njoints)):
            joint = self.model.joints[j]
            if joint.nq == 1:
                out[i] = q[joint.idx_q]
            else:
                out[i] = math.atan2(q[joint.idx_q + 1], q[joint.idx_q])
        return out

    def base_pose_of(self, q: np.ndarray) -> Pose:
        """The base pose in ``q`` (identity for a fixed base)."""
        if not self.floating:
            return Pose()
        return Pose(np.array(q[:3]), pin.Quaternion(np.array(q[3:7])).normalized().toRotationMatrix())

    def configuration(self, values: np.ndarray, base_pose: Pose | None = None) -> np.ndarray:
        """Pinocchio's ``q`` from actuated joint values (model order) and the base pose."""
        q = np.zeros(self.model.nq)
        if self.floating:
            pose = base_pose or Pose()
            q[:3] = pose.position
            q[3:7] = pin.Quaternion(np.asarray(pose.rotation)).coeffs()
        for i, j in enumerate(range(self._first_joint, self.model.njoints)):
            joint, v = self.model.joints[j], values[i]
            if joint.nq == 1:
                q[joint.idx_q] = v
            else:
                q[joint.idx_q : joint.idx_q + 2] = (math.cos(v), math.sin(v))
        return q

    def values(self, posture: object = None, field_name: str = "posture") -> tuple[np.ndarray, Pose]:
        """Actuated joint values and the base pose of ``posture``: an SRDF state name (None:
        the robot's default state); a mapping joint name -> value, complete, or with a key
        ``state`` naming the SRDF state that gives the joints it omits (and the base pose); or
        a list of values in model order."""
        if posture is None:
            if self.default_posture is None:
                raise InvalidInputError(field_name, None, "give a posture (this robot has no default SRDF state)")
            posture = self.default_posture
        if isinstance(posture, str):
            q = self.reference(posture, field_name)
            return self.joint_values_of(q), self.base_pose_of(q)
        if isinstance(posture, Mapping) and "state" in posture:
            q = self.reference(str(posture["state"]), f"{field_name}.state")
            values = self.joint_values_of(q)
            given = joint_values(
                field_name, {k: v for k, v in posture.items() if k != "state"}, self.joint_names, require_all=False
            )
            values = np.where(np.isnan(given), values, given)
            return values, self.base_pose_of(q)
        return joint_values(field_name, posture, self.joint_names), Pose()

    def check_limits(self, values: np.ndarray, field_name: str = "posture", tol: float = LIMIT_TOLERANCE) -> None:
        """Raise :class:`InvalidInputError` naming the first joint outside its limits."""
        for i, joint in enumerate(self.joint_names):
            v, lo, hi = values[i], self.lower_limits[i], self.upper_limits[i]
            if v < lo - tol or v > hi + tol:
                raise InvalidInputError(f"{field_name}.{joint}", float(v), f"outside the joint limits [{lo:g}, {hi:g}]")

    def at(
        self,
        posture: object = None,
        base_pose: Pose | None = None,
        check_limits: bool = True,
        field_name: str = "posture",
    ) -> RobotPosture:
        """The robot at ``posture`` (see :meth:`values`) with the base at ``base_pose`` (None:
        the SRDF state's base pose, or the world origin for joint values alone)."""
        values, state_pose = self.values(posture, field_name)
        if check_limits:
            self.check_limits(values, field_name)
        pose = base_pose if base_pose is not None else state_pose
        return RobotPosture._make(self, values, pose)


@dataclass(frozen=True, eq=False)
class RobotPosture:
    """The robot at one posture, kinematics computed. Build it with :meth:`Robot.at`.

    values: actuated joint values, model order (read-only) [rad or m]; base_pose: the base in
    the world; q: Pinocchio's configuration (read-only).
    """

    robot: Robot
    values: np.ndarray
    base_pose: Pose
    q: np.ndarray
    _data: Any = field(repr=False)

    @classmethod
    def _make(cls, robot: Robot, values: np.ndarray, base_pose: Pose) -> RobotPosture:
        values = np.array(values, dtype=float)
        q = robot.configuration(values, base_pose)
        data = robot.model.createData()
        pin.forwardKinematics(robot.model, data, q)
        pin.updateFramePlacements(robot.model, data)
        pin.computeJointJacobians(robot.model, data, q)
        pin.centerOfMass(robot.model, data, q, False)
        values.setflags(write=False)
        q.setflags(write=False)
        return cls(robot, values, robot.base_pose_of(q), q, data)

    def __repr__(self) -> str:
        return f"RobotPosture({self.robot.name!r}, base at {np.array2string(self.base_pose.position, precision=4)})"

    def as_dict(self) -> dict[str, float]:
        """Joint name -> value."""
        return {j: float(v) for j, v in zip(self.robot.joint_names, self.values)}

    def _frame_id(self, frame: str) -> int:
        return self.robot.model.getFrameId(self.robot.check_link(frame, "frame"))

    def placement(self, frame: str) -> pin.SE3:
        """``T_world_frame`` (a copy)."""
        return pin.SE3(self._data.oMf[self._frame_id(frame)])

    @property
    def com(self) -> np.ndarray:
        """The whole robot's centre of mass in the world [m]."""
        return np.array(self._data.com[0])

    def point_jacobian(self, frame: str, point: np.ndarray) -> np.ndarray:
        """``6 x nv`` Jacobian of ``point`` (world [m]) taken as fixed on the frame's link: rows
        0-2 its linear velocity, rows 3-5 the link's angular velocity, world axes."""
        fid = self._frame_id(frame)
        J = pin.getFrameJacobian(self.robot.model, self._data, fid, _LWA)
        return shift_jacobians(J, np.asarray(point, dtype=float), self._data.oMf[fid].translation)

    def generalized_gravity(self, gravity: Sequence[float] | np.ndarray) -> np.ndarray:
        """``g(q) = rnea(q, 0, 0)`` (nv) under ``gravity`` [m/s^2], world frame: the generalized
        forces that hold the robot still (base rows first for a floating robot)."""
        model = pin.Model(self.robot.model)
        model.gravity = pin.Motion(np.asarray(gravity, dtype=float).reshape(3), np.zeros(3))
        nv = model.nv
        return pin.rnea(model, model.createData(), self.q, np.zeros(nv), np.zeros(nv)).copy()


def load_robot(robot: str | Path | Mapping[str, Any], base_dir: Path | None = None, **options: Any) -> Robot:
    """A known robot by name (:data:`KNOWN_ROBOTS`), or a robot from a URDF path."""
    if isinstance(robot, str) and robot in KNOWN_ROBOTS:
        return Robot.from_name(robot, **options)
    path = Path(str(robot)).expanduser()
    if path.suffix.lower() != ".urdf":
        raise InvalidInputError(
            "robot", str(robot), f"unknown robot; known robots: {', '.join(KNOWN_ROBOTS)}, or a .urdf path"
        )
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    return Robot(path, (path.parent,), **options)
