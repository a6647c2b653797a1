"""A floating-base robot standing on planes: contacts, ``G`` about the CoM, ``J``, ``g``, the task.

The robot is the "object" whose equilibrium is asked for. Whole-body statics at the posture
``q`` (free-flyer root, ``nv = 6 + n``):

    rnea(q, 0, 0) = S^T tau + sum_i J_i^T f_i + sum_l J_l^T f_l

with ``f_i = R_i x_i`` the force of the environment on the robot at contact ``i`` (frame
``R_i = [t1 t2 n]``, ``n`` the plane's normal into the robot), ``J_i`` the Jacobian of the
contact point taken as a point of the foot's link (with the torsion row ``n^T J_w`` for a soft
contact), and ``f_l`` the loads (a payload's weight, a push) at points of links. The six base
rows are the equilibrium ``G x = F``: ``G`` maps contact wrenches to the wrench about the
robot's centre of mass (world axes) and ``F = (-m g - sum f_l, -sum (p_l - c) x f_l)``. The
other rows give ``tau = g_a - J_a^T x``, the hand form ``tau = J^T x + g_ext`` with
``J := -J_a`` and ``g_ext := g_a`` (the actuated rows of ``rnea(q, 0, 0) - sum_l J_l^T f_l``),
bounded by the effort limits. Everything is in the world frame.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.contacts import Contact
from ..core.exceptions import InvalidInputError
from ..core.grasp import Grasp
from ..core.problems import Bounds
from ..core.spec import GraspSpec, PayloadTask
from ..core.validate import require_numbers
from ..hand.hand_grasp import effort_bounds
from ..hand.model import DEFAULT_GRAVITY
from .feet import FootShape, foot_shape, plane_contacts
from .model import RobotPosture

#: Largest ``|gap|`` between a foot and its plane still taken as contact [m].
DEFAULT_STANCE_TOLERANCE = 2e-3

#: Default Coulomb friction of a foot on the ground [-].
DEFAULT_FRICTION = 0.7

#: Rows of a point Jacobian's actuated columns below this norm: the point is on the base.
_ON_BASE = 1e-12


def _vec3(where: str, value: object) -> np.ndarray:
    require_numbers(where, value)
    try:
        v = np.array(value, dtype=float).reshape(3)
    except (TypeError, ValueError) as err:
        raise InvalidInputError(where, value, "must be 3 numbers") from err
    if not np.all(np.isfinite(v)):
        raise InvalidInputError(where, value, "must be finite")
    return v


@dataclass(frozen=True, eq=False)
class Surface:
    """A plane the robot stands on or leans against: a ``point`` on it [m] and its unit
    ``normal`` pointing into the robot's side (world frame)."""

    name: str
    point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        p = _vec3(f"surfaces.{self.name}.point", self.point)
        n = _vec3(f"surfaces.{self.name}.normal", self.normal)
        length = float(np.linalg.norm(n))
        if length < 1e-12:
            raise InvalidInputError(f"surfaces.{self.name}.normal", self.normal, "must be non-zero")
        n = n / length
        for a in (p, n):
            a.setflags(write=False)
        object.__setattr__(self, "point", p)
        object.__setattr__(self, "normal", n)

    @classmethod
    def from_dict(cls, name: str, value: object) -> Surface:
        """``{point, normal}`` or ``{height}`` (a horizontal plane at that height [m])."""
        if not isinstance(value, Mapping):
            raise InvalidInputError(f"surfaces.{name}", value, "must be {point, normal} or {height}")
        unknown = set(value) - {"point", "normal", "height"}
        if unknown:
            key = sorted(unknown)[0]
            raise InvalidInputError(f"surfaces.{name}.{key}", value[key], "unknown key; use point, normal, height")
        if "height" in value:
            if "point" in value:
                raise InvalidInputError(f"surfaces.{name}", dict(value), "give point or height, not both")
            require_numbers(f"surfaces.{name}.height", value["height"])
            return cls(name, np.array([0.0, 0.0, float(value["height"])]), value.get("normal", (0.0, 0.0, 1.0)))
        return cls(name, value.get("point", (0.0, 0.0, 0.0)), value.get("normal", (0.0, 0.0, 1.0)))

    def moved(self, R: np.ndarray, t: np.ndarray) -> Surface:
        """The plane after the rigid motion ``p -> R p + t``."""
        return Surface(self.name, R @ self.point + t, R @ self.normal)


GROUND = Surface("ground")


@dataclass(frozen=True)
class FootContact:
    """Which foot touches which surface and how: contact model (``pcwf``; ``sfce``/``sfcl``
    with torsion ``mu_t`` [m]), Coulomb ``mu`` [-], and a ``radius`` [m] overriding the
    URDF's shape (a sphere about the link's origin). A sole foot with ``pcwf`` is its four
    corners, each ``pcwf``; with ``sfce``/``sfcl`` it is one soft contact at the sole's centre."""

    foot: str
    surface: str = "ground"
    model: str = "pcwf"
    mu: float = DEFAULT_FRICTION
    mu_t: float | None = None
    radius: float | None = None

    def __post_init__(self) -> None:
        Contact(np.zeros(3), np.array([0.0, 0.0, 1.0]), self.model, self.mu, self.mu_t)  # checks the parameters


@dataclass(frozen=True, eq=False)
class PointLoad:
    """A force on the robot at a point of a link: ``force`` [N] (world), ``link`` and ``point``
    [m] in the link's frame; ``mass`` [kg] when it is a payload's weight (None: a push)."""

    link: str
    point: np.ndarray
    force: np.ndarray
    mass: float | None = None


@dataclass(frozen=True, eq=False)
class StanceContact:
    """One contact of the stance: its ``name`` (the foot, ``foot.c0..c3`` for sole corners),
    foot and link, point on the surface (world) [m], inward normal, gap [m], surface name."""

    name: str
    foot: str
    link: str
    point: np.ndarray
    normal: np.ndarray
    gap: float
    surface: str
    model: str
    mu: float


@dataclass(frozen=True, eq=False)
class Stance:
    """The robot at a posture on its contacts: everything a problem needs, world frame.

    grasp: contacts and ``G`` about the centre of mass ``com`` [m]; contact_jacobian: the
    ``m x nv`` rows ``R_i^T J_p`` (+ ``n^T J_w``); jacobian: ``J := -J_a (m x n)``; generalized
    gravity: ``rnea(q, 0, 0) - sum_l J_l^T f_l`` (nv) [N, N m]; gravity_torques: its actuated
    rows ``g_a`` [N m]; wrench: ``F`` [N, N m]; effort_lower, effort_upper [N m].
    """

    posture: RobotPosture
    surfaces: Mapping[str, Surface]
    contacts: tuple[StanceContact, ...]
    grasp: Grasp
    contact_jacobian: np.ndarray
    jacobian: np.ndarray
    generalized_gravity: np.ndarray
    gravity_torques: np.ndarray
    gravity: np.ndarray
    wrench: np.ndarray
    effort_lower: np.ndarray
    effort_upper: np.ndarray
    com: np.ndarray
    loads: tuple[PointLoad, ...] = ()
    payload_point: tuple[str, np.ndarray] | None = None
    push_direction: tuple[str, np.ndarray, np.ndarray] | None = None
    weights: np.ndarray | None = None

    @property
    def robot(self) -> Any:
        return self.posture.robot

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.robot.joint_names

    @property
    def contact_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.contacts)

    @property
    def mass(self) -> float:
        return float(self.robot.mass)

    @property
    def bounds(self) -> Bounds:
        return Bounds(
            jacobian=self.jacobian,
            gravity=self.gravity_torques,
            effort_lower=self.effort_lower,
            effort_upper=self.effort_upper,
        )

    def joint_torques(self, x: np.ndarray) -> np.ndarray:
        """``tau = g_a - J_a^T x`` [N m] for the contact wrench ``x``."""
        return self.jacobian.T @ np.asarray(x, dtype=float) + self.gravity_torques

    def contact_forces(self, x: np.ndarray) -> np.ndarray:
        """``(k, 3)`` forces of the environment on the robot, world frame [N]."""
        return np.array([c.frame @ xi[:3] for c, xi in zip(self.grasp.contacts, self.grasp.split(np.asarray(x)))])

    def on_base(self, link: str, point_world: np.ndarray) -> bool:
        """True when the point of ``link`` moves with the base alone (no actuated joint moves it)."""
        J = self.posture.point_jacobian(link, point_world)
        return bool(np.linalg.norm(J[:, self.robot.actuated_v]) <= _ON_BASE)

    def _capacity_task(
        self, link: str, point: np.ndarray, per_unit: np.ndarray, unit: float, skip: str
    ) -> PayloadTask | None:
        T = self.posture.placement(link)
        p = T.act(point)
        if not self.on_base(link, p):
            return None
        direction = np.concatenate([-per_unit, -np.cross(p - self.com, per_unit)])
        base = np.array(self.wrench, dtype=float)
        for load in self.loads:
            if skip == "payload" and load.mass is not None or skip == "push" and load.mass is None:
                if load.link == link and np.allclose(load.point, point):
                    pl = self.posture.placement(load.link).act(load.point)
                    base = base + np.concatenate([load.force, np.cross(pl - self.com, load.force)])
        return PayloadTask(direction, base, unit, self.joint_names, self.contact_names, self.robot.note)

    def payload_task(self) -> PayloadTask | None:
        """The payload question: the largest mass [kg] at the payload point (the base's origin
        unless a payload is given) on top of the other loads; None when that point is moved by
        an actuated joint (the joint torques would then depend on the mass)."""
        if self.payload_point is None or not np.any(self.gravity):
            return None
        link, point = self.payload_point
        return self._capacity_task(
            link, point, np.asarray(self.gravity), float(np.linalg.norm(self.gravity)), "payload"
        )

    def push_task(self) -> PayloadTask | None:
        """The push question: the largest force [N] along the push direction at the push point
        (on the base); its ``gravity`` is 1, so that the capacity reads in newtons."""
        if self.push_direction is None:
            return None
        link, point, u = self.push_direction
        return self._capacity_task(link, point, u, 1.0, "push")

    def matrices(self) -> dict[str, Any]:
        """JSON-ready: robot (URDF, base pose), posture, contacts, and the CoM."""
        pose = self.posture.base_pose
        import pinocchio as pin

        quat = pin.Quaternion(np.asarray(pose.rotation)).coeffs()
        return {
            "robot": {
                "name": self.robot.name,
                "urdf": str(self.robot.urdf_path),
                "base_pose": {"position": pose.position.tolist(), "orientation": [float(v) for v in quat]},
                "mass": self.mass,
                "center_of_mass": self.com.tolist(),
            },
            "posture": self.posture.as_dict(),
            "contacts": [
                {
                    "name": sc.name,
                    "foot": sc.foot,
                    "link": sc.link,
                    "surface": sc.surface,
                    "point": sc.point.tolist(),
                    "frame": c.frame.tolist(),
                    "gap": sc.gap,
                    "model": sc.model,
                    "mu": sc.mu,
                }
                for sc, c in zip(self.contacts, self.grasp.contacts)
            ],
        }

    def to_spec(self, source: str = "") -> GraspSpec:
        """The stance as a grasp spec: ``analyze`` answers it as it does a hand grasp."""
        return GraspSpec(
            grasp=self.grasp,
            wrench=self.wrench,
            bounds=self.bounds,
            weights=self.weights,
            joint_names=self.joint_names,
            matrices=self.matrices(),
            source=source,
            payload=self.payload_task(),
        )

    def moved(self, R: np.ndarray, t: np.ndarray) -> dict[str, Any]:
        """Keyword arguments of :func:`stance_at_posture` for the same stance after the rigid
        motion ``p -> R p + t`` of robot, surfaces, loads and gravity together."""
        from ..hand.objects import Pose

        pose = self.posture.base_pose
        new_pose = Pose(R @ pose.position + t, R @ pose.rotation)
        return {
            "posture": self.robot.at(self.posture.as_dict(), new_pose),
            "surfaces": [s.moved(R, t) for s in self.surfaces.values()],
            "gravity": R @ self.gravity,
        }


def as_foot_contact(item: FootContact | Mapping[str, Any] | str, where: str) -> FootContact:
    """A foot contact from itself, a foot name or ``{foot, surface, model, mu, mu_t, radius}``."""
    if isinstance(item, FootContact):
        return item
    if isinstance(item, str):
        return FootContact(item)
    if not isinstance(item, Mapping):
        raise InvalidInputError(where, item, "must be {foot, surface, model, mu, mu_t, radius} or a foot name")
    keys = {"foot", "surface", "model", "mu", "mu_t", "radius"}
    unknown = set(item) - keys
    if unknown:
        key = sorted(unknown)[0]
        raise InvalidInputError(f"{where}.{key}", item[key], f"unknown key; use {', '.join(sorted(keys))}")
    if "foot" not in item:
        raise InvalidInputError(f"{where}.foot", None, "is required")
    try:
        return FootContact(
            str(item["foot"]),
            str(item.get("surface", "ground")),
            item.get("model", "pcwf"),
            item.get("mu", DEFAULT_FRICTION),
            item.get("mu_t"),
            item.get("radius"),
        )
    except InvalidInputError as err:
        raise InvalidInputError(f"{where}.{err.field}", err.value, err.reason) from err


def _load(
    where: str, value: object, posture: RobotPosture, gravity: np.ndarray, payload: bool
) -> tuple[PointLoad, np.ndarray]:
    """A payload ``{mass, link, point}`` or a push ``{force | direction, link, point}``."""
    if not isinstance(value, Mapping):
        raise InvalidInputError(where, value, "must be a mapping")
    keys = {"mass", "link", "point"} if payload else {"force", "direction", "link", "point"}
    unknown = set(value) - keys
    if unknown:
        key = sorted(unknown)[0]
        raise InvalidInputError(f"{where}.{key}", value[key], f"unknown key; use {', '.join(sorted(keys))}")
    robot = posture.robot
    link = robot.check_link(value.get("link", robot.root_link), f"{where}.link")
    point = _vec3(f"{where}.point", value.get("point", (0.0, 0.0, 0.0)))
    direction = np.zeros(3)
    if payload:
        require_numbers(f"{where}.mass", value.get("mass", 0.0))
        mass = float(value.get("mass", 0.0))
        if not math.isfinite(mass) or mass < 0:
            raise InvalidInputError(f"{where}.mass", value.get("mass"), "must be a finite number >= 0 [kg]")
        force = mass * gravity
    else:
        mass = None
        force = _vec3(f"{where}.force", value.get("force", (0.0, 0.0, 0.0)))
        if "direction" in value:
            direction = _vec3(f"{where}.direction", value["direction"])
        elif np.any(force):
            direction = force.copy()
        length = float(np.linalg.norm(direction))
        if length < 1e-12:
            raise InvalidInputError(f"{where}.direction", value.get("direction"), "give a non-zero direction or force")
        direction = direction / length
    return PointLoad(link, point, force, mass), direction


def stance_at_posture(
    posture: RobotPosture,
    contacts: Sequence[FootContact | Mapping[str, Any] | str],
    *,
    surfaces: Sequence[Surface] | Mapping[str, Surface] = (GROUND,),
    gravity: Sequence[float] | np.ndarray = DEFAULT_GRAVITY,
    payload: Mapping[str, Any] | None = None,
    push: Mapping[str, Any] | None = None,
    effort_limits: object = None,
    weights: object = None,
    tolerance: float = DEFAULT_STANCE_TOLERANCE,
    field_name: str = "contacts",
) -> Stance:
    """The stance of the robot at ``posture`` with the feet of ``contacts`` on ``surfaces``.

    gravity [m/s^2] (world); payload: ``{mass [kg], link (default the base), point [m] in the
    link frame}``, a weight carried by the robot; push: ``{force [N] (world), direction, link,
    point}``, a force on the robot (its direction is the push capacity's); effort_limits:
    overrides of the URDF's [N m] (:func:`~handgrasp.hand.hand_grasp.effort_bounds`); weights:
    one per contact point, MAXDET's normal-force weights; tolerance [m]: the largest ``|gap|``
    of a foot from its surface. Errors name the contact at fault.
    """
    robot = posture.robot
    if not robot.floating:
        raise InvalidInputError("robot", robot.name, "a stance needs a floating base (a fixed robot is a hand)")
    fn = field_name
    surface_map = dict(surfaces) if isinstance(surfaces, Mapping) else {s.name: s for s in surfaces}
    items = tuple(as_foot_contact(c, f"{fn}[{i}]") for i, c in enumerate(contacts))
    if not items:
        raise InvalidInputError(fn, [], "a stance needs at least one foot in contact")
    g_vec = _vec3("gravity", gravity)

    located: list[StanceContact] = []
    core_contacts: list[Contact] = []
    rows: list[np.ndarray] = []
    seen: list[str] = []
    com = posture.com
    for i, fc in enumerate(items):
        where = f"{fn}[{i}]"
        foot = robot.foot(fc.foot, f"{where}.foot")
        if foot.name in seen:
            raise InvalidInputError(f"{where}.foot", fc.foot, "the foot is listed twice")
        seen.append(foot.name)
        if fc.surface not in surface_map:
            raise InvalidInputError(
                f"{where}.surface", fc.surface, f"unknown surface; surfaces: {', '.join(surface_map)}"
            )
        surface = surface_map[fc.surface]
        shape: FootShape = foot_shape(robot, foot.link, fc.radius, where)
        T = posture.placement(foot.link)
        touches = plane_contacts(shape, T, surface.point, surface.normal)
        for pc in touches:
            if abs(pc.gap) > tolerance:
                what = "is above" if pc.gap > 0 else "is below"
                raise InvalidInputError(
                    f"{where}.foot", fc.foot,
                    f"the foot {what} surface {surface.name!r} by {abs(pc.gap):.6g} m, beyond the contact tolerance "
                    f"{tolerance:g} m; change the posture or the base pose",
                )  # fmt: skip
        if shape.kind == "sole" and fc.model != "pcwf":
            # one soft contact at the sole's centre
            point = np.mean([pc.point for pc in touches], axis=0)
            gap = float(np.mean([pc.gap for pc in touches]))
            names_points = [(foot.name, point, gap)]
        elif shape.kind == "sole":
            names_points = [(f"{foot.name}.c{j}", pc.point, pc.gap) for j, pc in enumerate(touches)]
        else:
            names_points = [(foot.name, touches[0].point, touches[0].gap)]
        for name, point, gap in names_points:
            try:
                c = Contact(point - com, surface.normal, fc.model, fc.mu, fc.mu_t)
            except InvalidInputError as err:
                raise InvalidInputError(f"{where}.{err.field}", err.value, err.reason) from err
            core_contacts.append(c)
            located.append(
                StanceContact(
                    name, foot.name, foot.link, np.array(point), surface.normal, gap, surface.name, fc.model, c.mu
                )
            )
            J6 = posture.point_jacobian(foot.link, point)
            rows.append(c.frame.T @ J6[:3])
            if c.is_soft:
                rows.append((c.normal @ J6[3:])[None, :])
    grasp = Grasp(tuple(core_contacts))
    Jc = np.vstack(rows)

    loads: list[PointLoad] = []
    payload_point: tuple[str, np.ndarray] | None = (robot.root_link, np.zeros(3))
    push_direction: tuple[str, np.ndarray, np.ndarray] | None = None
    if payload is not None:
        load, _ = _load("payload", payload, posture, g_vec, True)
        loads.append(load)
        payload_point = (load.link, load.point)
    if push is not None:
        load, u = _load("push", push, posture, g_vec, False)
        loads.append(load)
        push_direction = (load.link, load.point, u)

    g_full = posture.generalized_gravity(g_vec)
    F = np.concatenate([-robot.mass * g_vec, np.zeros(3)])
    for load in loads:
        p = posture.placement(load.link).act(load.point)
        g_full = g_full - posture.point_jacobian(load.link, p)[:3].T @ load.force
        F = F - np.concatenate([load.force, np.cross(p - com, load.force)])
    act = robot.actuated_v
    J = -Jc[:, act]
    g_a = g_full[act].copy()

    lower, upper = effort_bounds(robot, effort_limits)
    w_arr = None
    if weights is not None:
        require_numbers("weights", weights)
        w_arr = np.broadcast_to(np.array(weights, dtype=float), (grasp.k,)).copy()
        if not np.all(np.isfinite(w_arr)) or np.any(w_arr < 0):
            raise InvalidInputError("weights", weights, f"must be {grasp.k} finite numbers >= 0, one per contact point")
    for a in (Jc, J, g_full, g_a, g_vec, F, com):
        a.setflags(write=False)
    return Stance(
        posture=posture,
        surfaces=surface_map,
        contacts=tuple(located),
        grasp=grasp,
        contact_jacobian=Jc,
        jacobian=J,
        generalized_gravity=g_full,
        gravity_torques=g_a,
        gravity=g_vec,
        wrench=F,
        effort_lower=lower,
        effort_upper=upper,
        com=com,
        loads=tuple(loads),
        payload_point=payload_point,
        push_direction=push_direction,
        weights=w_arr,
    )
