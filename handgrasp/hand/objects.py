"""Objects to grasp: primitive shapes (sphere, box, cylinder) and trimesh meshes.

An object has a pose ``T_base_object`` in the hand's base frame. Its frame's origin is the
object's *reference point*, about which grasp maps and wrenches are taken (for the primitives:
the geometric centre). The optional mass [kg] and centre of mass (object frame) give the
object's weight.

The geometry a grasp needs is the signed distance from a point to the surface, the closest
surface point and the outward normal there (:meth:`GraspObject.closest_surface`), and from it
the contact of a sphere (a fingertip) with the object (:func:`sphere_contact`):
contact point on the surface, inward normal (the direction the finger pushes on the object)
and gap (signed distance from the sphere to the surface, negative when it penetrates).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.exceptions import InvalidInputError
from ..core.vectors import cross


def _vec(name: str, value: object, n: int = 3) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidInputError(name, value, f"must be {n} numbers") from err
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise InvalidInputError(name, value, f"must be {n} finite numbers")
    return a


def _positive(name: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as err:
        raise InvalidInputError(name, value, "must be a number") from err
    if not math.isfinite(v) or v <= 0.0:
        raise InvalidInputError(name, value, "must be a finite number > 0")
    return v


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


# ---------------------------------------------------------------------------------------------
# Poses


def rotation_from_quaternion(xyzw: Sequence[float], name: str = "orientation") -> np.ndarray:
    """Rotation matrix of a quaternion ``(x, y, z, w)`` (normalized here)."""
    q = _vec(name, xyzw, 4)
    norm = float(np.linalg.norm(q))
    if norm < 1e-12:
        raise InvalidInputError(name, list(xyzw), "quaternion must be non-zero")
    x, y, z, w = q / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def rotation_from_rpy(rpy: Sequence[float], name: str = "orientation") -> np.ndarray:
    """Rotation matrix ``Rz(yaw) Ry(pitch) Rx(roll)`` (the URDF convention)."""
    r, p, y = _vec(name, rpy, 3)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


@dataclass(frozen=True, eq=False)
class Pose:
    """A rigid transform ``T_base_object``: ``p_base = rotation @ p_object + position``."""

    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        p = _vec("position", self.position)
        try:
            R = np.array(self.rotation, dtype=float)
        except (TypeError, ValueError) as err:
            raise InvalidInputError("orientation", self.rotation, "must be a 3 x 3 rotation matrix") from err
        if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-8) or np.linalg.det(R) < 0:
            raise InvalidInputError("orientation", self.rotation, "must be a 3 x 3 rotation matrix")
        object.__setattr__(self, "position", _readonly(p))
        object.__setattr__(self, "rotation", _readonly(R))

    @classmethod
    def from_quaternion(cls, position: Sequence[float], xyzw: Sequence[float]) -> Pose:
        return cls(np.asarray(position, dtype=float), rotation_from_quaternion(xyzw))

    @classmethod
    def from_rpy(cls, position: Sequence[float], rpy: Sequence[float]) -> Pose:
        return cls(np.asarray(position, dtype=float), rotation_from_rpy(rpy))

    def transform_point(self, p_object: np.ndarray) -> np.ndarray:
        return self.rotation @ np.asarray(p_object, dtype=float) + self.position

    def inverse_transform_point(self, p_base: np.ndarray) -> np.ndarray:
        return self.rotation.T @ (np.asarray(p_base, dtype=float) - self.position)

    def compose(self, other: Pose) -> Pose:
        """``self * other``."""
        return Pose(self.rotation @ other.position + self.position, self.rotation @ other.rotation)

    @property
    def matrix(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.rotation, self.position
        return T


# ---------------------------------------------------------------------------------------------
# Objects


@dataclass(frozen=True, eq=False)
class SurfaceQuery:
    """Closest point of a surface to a query point, all in the base frame.

    distance: signed distance [m] (negative inside); point: closest surface point [m];
    normal: outward unit normal of the surface at ``point``.
    """

    distance: float
    point: np.ndarray
    normal: np.ndarray


@dataclass(frozen=True, eq=False)
class GraspObject:
    """Base of the objects: pose in the hand's base frame, optional mass [kg] and centre of
    mass (object frame [m], default the reference point)."""

    pose: Pose = field(default_factory=Pose, kw_only=True)
    mass: float | None = field(default=None, kw_only=True)
    center_of_mass: np.ndarray | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        if not isinstance(self.pose, Pose):
            raise InvalidInputError("object.pose", self.pose, "must be a Pose")
        if self.mass is not None:
            mass = float(self.mass)
            if not math.isfinite(mass) or mass < 0.0:
                raise InvalidInputError("object.mass", self.mass, "must be a finite number >= 0 [kg]")
            object.__setattr__(self, "mass", mass)
        com = np.zeros(3) if self.center_of_mass is None else _vec("object.center_of_mass", self.center_of_mass)
        object.__setattr__(self, "center_of_mass", _readonly(com))

    # -- to be provided by each shape: the query in the object frame --------------------------
    def _closest_local(self, p: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def closest_surface(self, point: Sequence[float] | np.ndarray) -> SurfaceQuery:
        """Signed distance, closest surface point and outward normal for ``point`` (base frame)."""
        p_local = self.pose.inverse_transform_point(np.asarray(point, dtype=float))
        d, q_local, n_local = self._closest_local(p_local)
        return SurfaceQuery(float(d), self.pose.transform_point(q_local), self.pose.rotation @ n_local)

    def signed_distance(self, point: Sequence[float] | np.ndarray) -> float:
        return self.closest_surface(point).distance

    # -- many points at once ------------------------------------------------------------------
    # shapes with an array form of the query (points (k, 3) in the object frame) provide it
    _closest_local_many = None  # a class attribute, not a field

    def closest_surfaces(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Signed distances ``(k,)`` [m], closest surface points ``(k, 3)`` [m] and outward
        normals ``(k, 3)`` of many points ``(k, 3)``, base frame: what :meth:`closest_surface`
        gives for each, computed with array operations (point by point for meshes)."""
        if self._closest_local_many is None:
            out = [self.closest_surface(c) for c in np.asarray(points, dtype=float)]
            return (
                np.array([s.distance for s in out], dtype=float).reshape(len(out)),
                np.array([s.point for s in out], dtype=float).reshape(len(out), 3),
                np.array([s.normal for s in out], dtype=float).reshape(len(out), 3),
            )
        R = self.pose.rotation
        p = (np.asarray(points, dtype=float) - self.pose.position) @ R  # R^T (p - o), row by row
        d, q, n = self._closest_local_many(p)
        return d, q @ R.T + self.pose.position, n @ R.T

    def signed_distances(self, points: np.ndarray) -> np.ndarray:
        """Signed distances ``(k,)`` [m] of many points ``(k, 3)`` (base frame)."""
        return self.closest_surfaces(points)[0]

    @property
    def com_offset(self) -> np.ndarray:
        """Centre of mass relative to the reference point, base-frame axes [m]."""
        assert self.center_of_mass is not None
        return self.pose.rotation @ self.center_of_mass

    def holding_wrench(self, gravity: Sequence[float] | np.ndarray) -> np.ndarray:
        """The wrench ``F = (f, tau)`` [N, N m] the fingers must apply (about the reference
        point, base frame) to hold the object still under ``gravity`` [m/s^2]:
        ``F = (-m g, -c x (m g))`` with ``c`` the centre-of-mass offset; zeros without a mass.
        """
        if not self.mass:
            return np.zeros(6)
        weight = self.mass * np.asarray(gravity, dtype=float).reshape(3)
        return np.concatenate([-weight, -cross(self.com_offset, weight)])

    def to_trimesh(self) -> Any:
        """The object's surface as a ``trimesh.Trimesh`` in the base frame."""
        mesh = self._local_trimesh()
        mesh.apply_transform(self.pose.matrix)
        return mesh

    def _local_trimesh(self) -> Any:
        raise NotImplementedError

    def moved(self, pose: Pose) -> GraspObject:
        """The same object at another pose."""
        import dataclasses

        return dataclasses.replace(self, pose=pose)


@dataclass(frozen=True, eq=False)
class Sphere(GraspObject):
    """A sphere of ``radius`` [m] centred on the object frame's origin."""

    radius: float = 0.05

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive("object.radius", self.radius))
        super().__post_init__()

    def _closest_local(self, p: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        r = float(np.linalg.norm(p))
        n = p / r if r > 1e-15 else np.array([0.0, 0.0, 1.0])
        return r - self.radius, self.radius * n, n

    def _closest_local_many(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r = np.sqrt(np.einsum("ki,ki->k", p, p))
        small = r <= 1e-15
        n = np.where(small[:, None], np.array([0.0, 0.0, 1.0]), p / np.where(small, 1.0, r)[:, None])
        return r - self.radius, self.radius * n, n

    def closest_surfaces(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # about the centre, in the base frame: no rotation (but at the centre, the object frame's z)
        diff = np.asarray(points, dtype=float) - self.pose.position
        r = np.sqrt(np.einsum("ki,ki->k", diff, diff))
        if np.any(r <= 1e-15):
            return super().closest_surfaces(points)
        n = diff / r[:, None]
        return r - self.radius, self.pose.position + self.radius * n, n

    def signed_distances(self, points: np.ndarray) -> np.ndarray:
        diff = np.asarray(points, dtype=float) - self.pose.position
        return np.sqrt(np.einsum("ki,ki->k", diff, diff)) - self.radius

    def _local_trimesh(self) -> Any:
        import trimesh

        return trimesh.creation.icosphere(subdivisions=3, radius=self.radius)


@dataclass(frozen=True, eq=False)
class Box(GraspObject):
    """A box of edge lengths ``size`` (x, y, z) [m] centred on the object frame's origin."""

    size: np.ndarray = field(default_factory=lambda: np.array([0.05, 0.05, 0.05]))

    def __post_init__(self) -> None:
        s = _vec("object.size", self.size)
        if np.any(s <= 0):
            raise InvalidInputError("object.size", self.size, "must be 3 numbers > 0 [m]")
        object.__setattr__(self, "size", _readonly(s))
        super().__post_init__()

    def _closest_local(self, p: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        h = self.size / 2
        excess = np.abs(p) - h
        if np.any(excess > 0):
            q = np.clip(p, -h, h)
            d = float(np.linalg.norm(p - q))
            return d, q, (p - q) / d
        k = int(np.argmax(excess))  # nearest face
        sign = 1.0 if p[k] >= 0 else -1.0
        q = p.copy()
        q[k] = sign * h[k]
        n = np.zeros(3)
        n[k] = sign
        return float(excess[k]), q, n

    def _closest_local_many(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h = self.size / 2
        excess = np.abs(p) - h
        outside = np.any(excess > 0, axis=1)
        q_out = np.clip(p, -h, h)  # outside: the clipped point
        diff = p - q_out
        d_out = np.sqrt(np.einsum("ki,ki->k", diff, diff))
        n_out = diff / np.where(outside, d_out, 1.0)[:, None]
        k = np.argmax(excess, axis=1)  # inside: the nearest face
        rows = np.arange(p.shape[0])
        sign = np.where(p[rows, k] >= 0, 1.0, -1.0)
        q_in = p.copy()
        q_in[rows, k] = sign * h[k]
        n_in = np.zeros_like(p)
        n_in[rows, k] = sign
        o = outside[:, None]
        return np.where(outside, d_out, excess[rows, k]), np.where(o, q_out, q_in), np.where(o, n_out, n_in)

    def _local_trimesh(self) -> Any:
        import trimesh

        return trimesh.creation.box(extents=self.size)


@dataclass(frozen=True, eq=False)
class Cylinder(GraspObject):
    """A solid cylinder of ``radius`` and ``height`` [m], axis along the object frame's z,
    centred on its origin (as URDF's ``<cylinder>``)."""

    radius: float = 0.03
    height: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive("object.radius", self.radius))
        object.__setattr__(self, "height", _positive("object.height", self.height))
        super().__post_init__()

    def _closest_local(self, p: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        R, hz = self.radius, self.height / 2
        rho = float(math.hypot(p[0], p[1]))
        u = np.array([p[0] / rho, p[1] / rho, 0.0]) if rho > 1e-15 else np.array([1.0, 0.0, 0.0])
        d_side, d_cap = rho - R, abs(p[2]) - hz
        sz = 1.0 if p[2] >= 0 else -1.0
        if d_side > 0 or d_cap > 0:
            rho_c, z_c = min(rho, R), float(np.clip(p[2], -hz, hz))
            q = rho_c * u + np.array([0.0, 0.0, z_c])
            diff = p - q
            d = float(np.linalg.norm(diff))
            return d, q, diff / d
        if d_side > d_cap:
            return d_side, R * u + np.array([0.0, 0.0, p[2]]), u
        return d_cap, np.array([p[0], p[1], sz * hz]), np.array([0.0, 0.0, sz])

    def _closest_local_many(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        R, hz = self.radius, self.height / 2
        rho = np.hypot(p[:, 0], p[:, 1])
        zero = 0 * rho
        axis = rho <= 1e-15
        safe = np.where(axis, 1.0, rho)
        u = np.where(axis[:, None], np.array([1.0, 0.0, 0.0]), np.stack([p[:, 0] / safe, p[:, 1] / safe, zero], 1))
        d_side, d_cap = rho - R, np.abs(p[:, 2]) - hz
        sz = np.where(p[:, 2] >= 0, 1.0, -1.0)
        outside = (d_side > 0) | (d_cap > 0)
        rho_c, z_c = np.minimum(rho, R), np.clip(p[:, 2], -hz, hz)
        q_out = rho_c[:, None] * u + np.stack([zero, zero, z_c], 1)
        diff = p - q_out
        d_out = np.sqrt(np.einsum("ki,ki->k", diff, diff))
        n_out = diff / np.where(outside, d_out, 1.0)[:, None]
        side = d_side > d_cap
        q_side = R * u + np.stack([zero, zero, p[:, 2]], 1)
        q_cap = np.stack([p[:, 0], p[:, 1], sz * hz], 1)
        n_cap = np.stack([zero, zero, sz], 1)
        d_in = np.where(side, d_side, d_cap)
        q_in = np.where(side[:, None], q_side, q_cap)
        n_in = np.where(side[:, None], u, n_cap)
        o = outside[:, None]
        return np.where(outside, d_out, d_in), np.where(o, q_out, q_in), np.where(o, n_out, n_in)

    def _local_trimesh(self) -> Any:
        import trimesh

        return trimesh.creation.cylinder(radius=self.radius, height=self.height, sections=64)


@dataclass(frozen=True, eq=False)
class MeshObject(GraspObject):
    """A closed triangle mesh (``trimesh.Trimesh``, object-frame vertices [m]).

    The signed distance uses trimesh's closest-point query; inside/outside needs a watertight
    mesh. Normals at a vertex or an edge are taken along the closest-point direction.
    """

    mesh: Any = None

    def __post_init__(self) -> None:
        import trimesh

        if not isinstance(self.mesh, trimesh.Trimesh):
            raise InvalidInputError("object.mesh", type(self.mesh).__name__, "must be a trimesh.Trimesh")
        if not self.mesh.is_watertight:
            raise InvalidInputError("object.mesh", "mesh", "must be watertight (closed) to tell inside from outside")
        super().__post_init__()

    def _closest_local(self, p: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        import trimesh

        points, distances, triangles = trimesh.proximity.closest_point(self.mesh, p[None, :])
        q, d, tri = points[0], float(distances[0]), int(triangles[0])
        inside = bool(self.mesh.contains(p[None, :])[0])
        if d > 1e-12:
            n = (p - q) / d * (-1.0 if inside else 1.0)
        else:
            n = np.asarray(self.mesh.face_normals[tri], dtype=float)
        return (-d if inside else d), q, n

    def _local_trimesh(self) -> Any:
        return self.mesh.copy()


# ---------------------------------------------------------------------------------------------
# A sphere touching the object


@dataclass(frozen=True, eq=False)
class SphereContact:
    """Where a sphere (a fingertip) meets the object, base frame.

    point: contact point on the object's surface [m]; normal: inward unit normal, the
    direction in which the sphere pushes on the object; gap: signed distance from the sphere
    to the surface [m] (positive: apart, negative: penetrating).
    """

    point: np.ndarray
    normal: np.ndarray
    gap: float


def sphere_contact(obj: GraspObject, center: Sequence[float] | np.ndarray, radius: float) -> SphereContact:
    """Contact of the sphere (``center`` [m], base frame; ``radius`` [m]) with ``obj``."""
    s = obj.closest_surface(center)
    return SphereContact(_readonly(s.point), _readonly(-s.normal), s.distance - float(radius))


# ---------------------------------------------------------------------------------------------
# From a document


def pose_from_dict(doc: Mapping[str, Any], where: str = "object") -> Pose:
    """``position`` (3) and ``orientation``: quaternion ``[x, y, z, w]``, ``rpy [r, p, y]``,
    or ``{quaternion: [...]}`` / ``{rpy: [...]}``; default identity."""
    position = _vec(f"{where}.position", doc.get("position", [0.0, 0.0, 0.0]))
    o = doc.get("orientation")
    if o is None:
        R = np.eye(3)
    elif isinstance(o, Mapping):
        keys = set(o)
        if keys == {"quaternion"}:
            R = rotation_from_quaternion(o["quaternion"], f"{where}.orientation.quaternion")
        elif keys == {"rpy"}:
            R = rotation_from_rpy(o["rpy"], f"{where}.orientation.rpy")
        else:
            raise InvalidInputError(f"{where}.orientation", o, "must be {quaternion: [x, y, z, w]} or {rpy: [r, p, y]}")
    else:
        n = len(o) if isinstance(o, (list, tuple)) else -1
        if n == 4:
            R = rotation_from_quaternion(o, f"{where}.orientation")
        elif n == 3:
            R = rotation_from_rpy(o, f"{where}.orientation")
        else:
            raise InvalidInputError(
                f"{where}.orientation", o, "must be a quaternion [x, y, z, w] or roll-pitch-yaw [r, p, y] [rad]"
            )
    return Pose(position, R)


_OBJECT_KEYS = {
    "sphere": {"radius"},
    "box": {"size"},
    "cylinder": {"radius", "height"},
    "mesh": {"file", "scale"},
}
_COMMON_KEYS = {"type", "position", "orientation", "mass", "center_of_mass"}


def object_from_dict(doc: Mapping[str, Any], base_dir: Path | None = None, where: str = "object") -> GraspObject:
    """An object from ``{type: sphere|box|cylinder|mesh, radius | size | height | file, position,
    orientation, mass, center_of_mass}`` (mesh ``file`` relative to ``base_dir``)."""
    if not isinstance(doc, Mapping):
        raise InvalidInputError(where, doc, "must be a mapping with a type")
    kind = doc.get("type")
    if kind not in _OBJECT_KEYS:
        raise InvalidInputError(f"{where}.type", kind, f"must be one of {', '.join(_OBJECT_KEYS)}")
    unknown = set(doc) - _COMMON_KEYS - _OBJECT_KEYS[kind]
    if unknown:
        key = sorted(unknown)[0]
        raise InvalidInputError(
            f"{where}.{key}",
            doc[key],
            f"unknown key for a {kind}; keys: {', '.join(sorted(_COMMON_KEYS | _OBJECT_KEYS[kind]))}",
        )
    for key in _OBJECT_KEYS[kind] - {"scale"}:
        if key not in doc:
            raise InvalidInputError(f"{where}.{key}", None, f"is required for a {kind}")
    pose = pose_from_dict(doc, where)
    mass = doc.get("mass")
    if mass is not None:
        try:
            mass = float(mass)
        except (TypeError, ValueError) as err:
            raise InvalidInputError(f"{where}.mass", mass, "must be a number [kg]") from err
        if not math.isfinite(mass) or mass < 0:
            raise InvalidInputError(f"{where}.mass", mass, "must be a finite number >= 0 [kg]")
    com = doc.get("center_of_mass")
    if com is not None:
        com = _vec(f"{where}.center_of_mass", com)
    common: dict[str, Any] = {"pose": pose, "mass": mass, "center_of_mass": com}
    try:
        if kind == "sphere":
            return Sphere(_positive(f"{where}.radius", doc["radius"]), **common)
        if kind == "box":
            size = _vec(f"{where}.size", doc["size"])
            if np.any(size <= 0):
                raise InvalidInputError(f"{where}.size", doc["size"], "must be 3 numbers > 0 [m]")
            return Box(size, **common)
        if kind == "cylinder":
            return Cylinder(
                _positive(f"{where}.radius", doc["radius"]), _positive(f"{where}.height", doc["height"]), **common
            )
    except InvalidInputError as err:
        if err.field.startswith(where):
            raise
        raise InvalidInputError(f"{where}.{err.field.split('.')[-1]}", err.value, err.reason) from err
    import trimesh

    path = Path(str(doc["file"])).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if not path.is_file():
        raise InvalidInputError(f"{where}.file", str(doc["file"]), f"mesh file not found ({path})")
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as err:  # trimesh raises many kinds on a bad file
        raise InvalidInputError(f"{where}.file", str(path), f"cannot read the mesh: {err}") from err
    scale = doc.get("scale", 1.0)
    try:
        mesh.apply_scale(float(scale) if np.ndim(scale) == 0 else np.asarray(scale, dtype=float))
    except (TypeError, ValueError) as err:
        raise InvalidInputError(f"{where}.scale", scale, "must be a number or 3 numbers") from err
    try:
        return MeshObject(mesh=mesh, **common)
    except InvalidInputError as err:
        raise InvalidInputError(f"{where}.file", str(path), err.reason) from err
