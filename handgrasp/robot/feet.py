"""Where a foot touches a plane: its shape read off the URDF's collision geometry.

A foot is a link (a frame of the model). Its shape is the first collision geometry of the
link, or, for a frame without geometry of its own (TALOS's ``left_sole_link``), of the links
it is rigidly attached to through fixed joints:

- a **sphere** (A1, Go1, ANYmal C): the contact point is the bottom of the sphere, its centre
  minus the radius along the plane's normal;
- a **mesh** (Go2's and Solo-12's feet): the contact point is the mesh vertex lowest along the
  plane's normal at the posture (the support point of the convex foot);
- a **box** (TALOS's soles): a flat foot, its four sole corners, those of the box face that
  looks down the foot frame's ``-z``; a box on a parent link is taken in the foot frame's
  ``xy`` plane (the URDF's sole frame marks the sole; its box only gives the extent).

``radius`` given: a sphere of that radius about the link's origin (0: the origin itself),
whatever the URDF holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.exceptions import InvalidInputError
from ..hand.model import resolve_uri

SHAPES = ("sphere", "mesh", "sole")


@dataclass(frozen=True, eq=False)
class FootShape:
    """A foot's collision shape in its link's frame.

    kind: ``sphere``, ``mesh`` or ``sole``; link: the foot's frame; center [m] and radius [m]
    of a sphere; vertices ``(N, 3)`` [m] of a mesh; corners ``(4, 3)`` [m] of a sole
    (counter-clockwise seen from above the sole); source: where the shape was read.
    """

    kind: str
    link: str
    center: np.ndarray
    radius: float = 0.0
    vertices: np.ndarray | None = None
    corners: np.ndarray | None = None
    source: str = ""


@dataclass(frozen=True, eq=False)
class PlaneContact:
    """A point where a foot touches a plane, world frame: ``point`` on the plane [m], the
    plane's unit ``normal`` into the robot, the ``gap`` [m] (positive: above the plane) and
    ``material``, the foot's own point (``point + gap * normal``) [m]."""

    point: np.ndarray
    normal: np.ndarray
    gap: float
    material: np.ndarray


def _rigid_chain(urdf: Any, link: str) -> list[tuple[str, np.ndarray]]:
    """``link`` and the links above it through fixed joints, each with ``T_link_other``."""
    by_child = {j.child: j for j in urdf.robot.joints}
    out = [(link, np.eye(4))]
    T = np.eye(4)  # T_link_current
    current = link
    while current in by_child and by_child[current].type == "fixed":
        j = by_child[current]
        origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)  # T_parent_current
        T = T @ np.linalg.inv(origin)
        current = j.parent
        out.append((current, T.copy()))
    return out


def _load_mesh(robot: Any, filename: str, scale: Any) -> np.ndarray:
    import trimesh

    path = resolve_uri(filename, robot.urdf_path.parent, robot.package_dirs)
    if not Path(path).is_file():
        raise InvalidInputError("robot.urdf", filename, "the foot's collision mesh was not found")
    mesh = trimesh.load(path, force="mesh")
    v = np.asarray(mesh.vertices, dtype=float)
    if scale is not None:
        v = v * np.broadcast_to(np.asarray(scale, dtype=float), (3,))
    return v


def foot_shape(robot: Any, link: str, radius: float | None = None, field_name: str = "foot") -> FootShape:
    """The shape of the foot ``link`` (see the module's docstring); ``radius`` [m]: a sphere
    about the link's origin instead."""
    robot.check_link(link, field_name)
    if radius is not None:
        r = float(radius)
        if not math.isfinite(r) or r < 0:
            raise InvalidInputError(f"{field_name}.radius", radius, "must be a finite number >= 0 [m]")
        return FootShape("sphere", link, np.zeros(3), r, source="given radius")
    for other, T_link_other in _rigid_chain(robot.urdf, link):
        link_obj = robot.urdf.link_map.get(other)
        if link_obj is None:
            continue
        for col in link_obj.collisions:
            geom = col.geometry
            if geom is None:
                continue
            T_other_geom = np.eye(4) if col.origin is None else np.asarray(col.origin, dtype=float)
            T = T_link_other @ T_other_geom
            where = f"collision of {other}"
            if geom.sphere is not None:
                center = T[:3, 3].copy()
                return FootShape("sphere", link, center, float(geom.sphere.radius), source=f"sphere {where}")
            if geom.box is not None:
                return FootShape(
                    "sole", link, T[:3, 3].copy(), corners=_sole_corners(T, geom.box.size, other != link),
                    source=f"box {where}",
                )  # fmt: skip
            if geom.mesh is not None:
                v = _load_mesh(robot, geom.mesh.filename, geom.mesh.scale)
                vertices = v @ T[:3, :3].T + T[:3, 3]
                vertices.setflags(write=False)
                return FootShape("mesh", link, vertices.mean(axis=0), vertices=vertices, source=f"mesh {where}")
    raise InvalidInputError(
        f"{field_name}.radius",
        None,
        f"link {link!r} (and the links it is fixed to) has no collision geometry; give radius [m] (0: its origin)",
    )


def _sole_corners(T_link_box: np.ndarray, size: Any, flatten: bool) -> np.ndarray:
    """The four corners of the box face looking down the link's ``-z`` (link frame)."""
    h = np.asarray(size, dtype=float) / 2
    R, p = T_link_box[:3, :3], T_link_box[:3, 3]
    k = int(np.argmax(np.abs(R[2])))  # the box axis closest to the link's z
    sign = -np.sign(R[2, k])  # the face whose outward normal points down
    a, b = [i for i in range(3) if i != k]
    corners = []
    for sa, sb in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
        c = np.zeros(3)
        c[k], c[a], c[b] = sign * h[k], sa * h[a], sb * h[b]
        corners.append(R @ c + p)
    out = np.array(corners)
    if flatten:
        out[:, 2] = 0.0
    # counter-clockwise seen from +z
    centre = out.mean(axis=0)
    angles = np.arctan2(out[:, 1] - centre[1], out[:, 0] - centre[0])
    out = out[np.argsort(angles)]
    out.setflags(write=False)
    return out


def plane_contacts(
    shape: FootShape, T_world_link: Any, plane_point: np.ndarray, plane_normal: np.ndarray
) -> list[PlaneContact]:
    """Where the foot touches the plane (one contact; four for a sole), world frame."""
    R, o = np.asarray(T_world_link.rotation), np.asarray(T_world_link.translation)
    n = np.asarray(plane_normal, dtype=float)
    p0 = np.asarray(plane_point, dtype=float)
    if shape.kind == "sphere":
        c = R @ shape.center + o
        bottom = c - shape.radius * n
        points = [bottom]
    elif shape.kind == "mesh":
        assert shape.vertices is not None
        W = shape.vertices @ R.T + o
        points = [W[int(np.argmin((W - p0) @ n))]]
    else:
        assert shape.corners is not None
        points = list(shape.corners @ R.T + o)
    out = []
    for material in points:
        gap = float((material - p0) @ n)
        point = material - gap * n
        for a in (point, material):
            a.setflags(write=False)
        out.append(PlaneContact(point, n, gap, material))
    return out
