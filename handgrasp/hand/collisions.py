"""Collision geometry of a hand and the object it holds: distances and penetration depths.

A grasp whose links pass through the object is no grasp. This module reads the URDF's
``<collision>`` geometry with Pinocchio (``pin.GeometryModel``, collision type; the distance
queries are coal's, which comes with Pinocchio) and measures, at a posture:

- every hand geometry against the object (primitives, and meshes as coal BVH models);
- the hand's own geometries against each other (self-collision), leaving out pairs on the
  same joint or on joints that are parent and child in the kinematic tree (the URDF's adjacent
  links), and the pairs an SRDF's ``<disable_collisions>`` names, when one is given.

Signed distances [m]: positive apart, negative inside. A :class:`Proximity` reports
``depth = -distance``, so a penetration has ``depth > 0``. The fingertip spheres that are the
grasp's contacts touch the object by design; they are reported separately as contacts.

Mesh link geometries are replaced by their convex hulls (coal's signed distance needs convex
shapes); a mesh object is queried as a triangle BVH, whose penetration depth coal takes from the
deepest triangle contact. All pairs are measured in one call of Pinocchio's ``computeDistances``
(about 40 us for the Allegro hand's 207 pairs).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from ..core.exceptions import InvalidInputError
from .model import Hand, HandPosture
from .objects import Box, Cylinder, GraspObject, MeshObject, Sphere

#: Pairs closer than this are reported [m] (a penetration is always reported).
DEFAULT_REPORT_DISTANCE = 1e-3

#: The name a hand geometry's partner gets when it is the grasped object.
OBJECT = "object"


@dataclass(frozen=True, eq=False, kw_only=True)
class Proximity:
    """Two geometries closer than the report distance.

    link: the hand link (URDF link name); other: ``"object"`` or another hand link;
    depth: penetration depth [m], positive when the two overlap, ``-distance`` when apart;
    point, other_point: the nearest (or deepest) points on each, base frame [m];
    fingertip: True for a fingertip sphere of the grasp against the object (a contact).
    """

    link: str
    other: str
    depth: float
    point: np.ndarray
    other_point: np.ndarray
    fingertip: bool = False

    @property
    def penetrating(self) -> bool:
        return self.depth > 0.0

    def to_json(self) -> dict[str, Any]:
        return {"link": self.link, "other": self.other, "depth": float(self.depth)}


@dataclass(frozen=True, eq=False, kw_only=True)
class CollisionReport:
    """The proximities of a hand at a posture (and of the object it holds, if any).

    proximities: every non-contact pair closer than ``report_distance`` [m], deepest first;
    contacts: the fingertip spheres of the grasp against the object (depth as above);
    report_distance: the threshold used [m].
    """

    proximities: tuple[Proximity, ...]
    contacts: tuple[Proximity, ...]
    report_distance: float

    @property
    def penetrations(self) -> tuple[Proximity, ...]:
        """The pairs that overlap (``depth > 0``)."""
        return tuple(p for p in self.proximities if p.penetrating)

    @property
    def deepest(self) -> Proximity | None:
        """The deepest non-contact pair, or None when nothing is within the report distance."""
        return self.proximities[0] if self.proximities else None

    @property
    def collision_free(self) -> bool:
        return not self.penetrations

    def to_json(self) -> list[dict[str, Any]]:
        return [p.to_json() for p in self.proximities]


def _object_geometry(obj: GraspObject) -> Any:
    """The object's shape as a coal collision geometry (object frame)."""
    if isinstance(obj, Sphere):
        return coal.Sphere(obj.radius)
    if isinstance(obj, Box):
        return coal.Box(*(float(s) for s in obj.size))
    if isinstance(obj, Cylinder):
        return coal.Cylinder(obj.radius, obj.height)
    if isinstance(obj, MeshObject):
        model = coal.BVHModelOBBRSS()
        model.beginModel(len(obj.mesh.faces), len(obj.mesh.vertices))
        model.addVertices(np.asarray(obj.mesh.vertices, dtype=float))
        model.addTriangles(np.asarray(obj.mesh.faces, dtype=np.int64))
        model.endModel()
        return model
    raise InvalidInputError("object.type", type(obj).__name__, "no collision geometry for this object type")


def _transform(rotation: np.ndarray, translation: np.ndarray) -> Any:
    return coal.Transform3s(np.asarray(rotation, dtype=float), np.asarray(translation, dtype=float))


def _disabled_pairs(srdf: str | Path | None, links: set[str]) -> set[frozenset[str]]:
    """The link pairs an SRDF's ``<disable_collisions link1 link2>`` names."""
    if srdf is None:
        return set()
    from lxml import etree

    path = Path(srdf).expanduser()
    if not path.is_file():
        raise InvalidInputError("hand.srdf", str(path), "SRDF file not found")
    try:
        root = etree.parse(str(path)).getroot()
    except etree.XMLSyntaxError as err:
        raise InvalidInputError("hand.srdf", str(path), f"SRDF is not valid XML: {err}") from err
    pairs = set()
    for item in root.iter("disable_collisions"):
        a, b = item.get("link1"), item.get("link2")
        if a in links and b in links:
            pairs.add(frozenset((a, b)))
    return pairs


class HandCollisionModel:
    """The collision geometry of ``hand`` from its URDF (built once; see :func:`collision_model`).

    geometries: the pin.GeometryObjects (placed on their joints); geometry_names: one per
    geometry; links: the link each belongs to; self_pairs: the
    geometry index pairs checked for self-collision (adjacent links and SRDF pairs left out).
    """

    def __init__(self, hand: Hand, srdf: str | Path | None = None) -> None:
        model = hand.model
        try:
            geometry = pin.buildGeomFromUrdf(
                model, str(hand.urdf_path), pin.GeometryType.COLLISION, None, [str(d) for d in hand.package_dirs]
            )
        except (ValueError, RuntimeError) as err:
            raise InvalidInputError("hand.urdf", str(hand.urdf_path), f"collision geometry: {err}") from err
        self.hand = hand
        self.geometries = list(geometry.geometryObjects)
        self._shapes = [self._convex(g.geometry) for g in self.geometries]
        self.geometry_names = tuple(g.name for g in self.geometries)
        self.links = tuple(model.frames[g.parentFrame].name for g in self.geometries)
        self._tip_finger = {
            i: finger
            for i, g in enumerate(self.geometries)
            for finger, tip in hand.fingertips.items()
            if self.links[i] == tip.frame and isinstance(g.geometry, coal.Sphere)
        }
        disabled = _disabled_pairs(srdf, set(self.links))
        parents = model.parents
        pairs = []
        for i in range(len(self.geometries)):
            for j in range(i + 1, len(self.geometries)):
                ji, jj = self.geometries[i].parentJoint, self.geometries[j].parentJoint
                if ji == jj or parents[ji] == jj or parents[jj] == ji:
                    continue
                if frozenset((self.links[i], self.links[j])) in disabled:
                    continue
                pairs.append((i, j))
        self.self_pairs = tuple(pairs)
        self._data = model.createData()
        self._scenes: dict[Any, _Scene] = {}

    @staticmethod
    def _convex(shape: Any) -> Any:
        """Meshes as their convex hulls (signed distances need convex shapes); primitives as they are."""
        if isinstance(shape, coal.BVHModelBase):
            shape.buildConvexRepresentation(False)
            return shape.convex
        return shape

    def link_mesh(self, posture: HandPosture, link: str) -> tuple[np.ndarray, np.ndarray]:
        """The collision geometry of ``link`` at ``posture`` as a triangle mesh in the base frame:
        ``(vertices (N, 3) [m], faces (M, 3))``, every geometry of the link merged."""
        import trimesh

        indices = [i for i, name in enumerate(self.links) if name == link]
        if not indices:
            known = ", ".join(sorted(set(self.links)))
            raise InvalidInputError("link", link, f"no collision geometry; links with one: {known}")
        meshes = []
        for i in indices:
            shape = self._shapes[i]
            if isinstance(shape, coal.Box):
                mesh = trimesh.creation.box(extents=2 * np.asarray(shape.halfSide))
            elif isinstance(shape, coal.Sphere):
                mesh = trimesh.creation.icosphere(subdivisions=2, radius=shape.radius)
            elif isinstance(shape, coal.Cylinder):
                mesh = trimesh.creation.cylinder(radius=shape.radius, height=2 * shape.halfLength, sections=24)
            elif isinstance(shape, coal.Capsule):
                mesh = trimesh.creation.capsule(radius=shape.radius, height=2 * shape.halfLength)
            elif hasattr(shape, "points"):
                mesh = trimesh.Trimesh(np.asarray(shape.points()), process=False).convex_hull
            else:
                continue
            T = posture.joint_placement(self.geometries[i].parentJoint) * self.geometries[i].placement
            mesh.apply_transform(T.homogeneous)
            meshes.append(mesh)
        merged = trimesh.util.concatenate(meshes) if meshes else trimesh.Trimesh()
        return np.asarray(merged.vertices, dtype=float), np.asarray(merged.faces, dtype=np.int64)

    def _scene(self, obj: GraspObject | None) -> _Scene:
        """The Pinocchio geometry model of the hand (convex shapes) with ``obj`` on the universe
        joint, its pairs, and its data; one per object shape, kept for reuse."""
        key = None if obj is None else _shape_key(obj)
        scene = self._scenes.get(key)
        if scene is not None:
            return scene
        gm = pin.GeometryModel()
        for g, shape in zip(self.geometries, self._shapes):
            gm.addGeometryObject(pin.GeometryObject(g.name, g.parentJoint, g.parentFrame, g.placement, shape))
        object_index = None
        if obj is not None:
            shape = _object_geometry(obj)
            object_index = gm.addGeometryObject(pin.GeometryObject(OBJECT, 0, 0, pin.SE3.Identity(), shape))
            for i in range(len(self.geometries)):
                gm.addCollisionPair(pin.CollisionPair(i, object_index))
        for i, j in self.self_pairs:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        data = pin.GeometryData(gm)
        for request in data.distanceRequests:
            request.enable_signed_distance = True
        pairs = list(gm.collisionPairs)
        scene = _Scene(
            model=gm,
            data=data,
            object_index=object_index,
            mesh=isinstance(obj, MeshObject),
            firsts=tuple(int(pair.first) for pair in pairs),
            seconds=tuple(int(pair.second) for pair in pairs),
            object_pair_indices=tuple(n for n, pair in enumerate(pairs) if pair.second == object_index),
            self_pair_indices=tuple(n for n, pair in enumerate(pairs) if pair.second != object_index),
        )
        if len(self._scenes) >= 16:  # a sweep over many object sizes: keep the latest few
            self._scenes.pop(next(iter(self._scenes)))
        self._scenes[key] = scene
        return scene

    def _measure(self, q: np.ndarray, obj: GraspObject | None, self_collision: bool) -> _Scene:
        """Every pair's distance at the configuration ``q`` (one ``computeDistances`` call), the
        object placed at its pose; the self pairs (de)activated only when that choice changes."""
        scene = self._scene(obj)
        if obj is not None:
            scene.model.geometryObjects[scene.object_index].placement = pin.SE3(obj.pose.rotation, obj.pose.position)
        if scene.self_collision != self_collision:
            for index in scene.self_pair_indices:
                (scene.data.activateCollisionPair if self_collision else scene.data.deactivateCollisionPair)(index)
            scene.self_collision = self_collision
        pin.computeDistances(self.hand.model, self._data, scene.model, scene.data, q)
        return scene

    def check(
        self,
        posture: HandPosture,
        obj: GraspObject | None = None,
        *,
        contact_fingers: tuple[str, ...] | list[str] = (),
        report_distance: float = DEFAULT_REPORT_DISTANCE,
        self_collision: bool = True,
    ) -> CollisionReport:
        """Distances at ``posture``: each hand geometry to ``obj``, and the self-collision pairs.

        contact_fingers: the fingers whose tip spheres are the grasp's contacts (reported as
        contacts, not as collisions); report_distance [m]: pairs farther apart are left out.
        All pairs are measured in one call of Pinocchio's ``computeDistances`` (coal).
        """
        if not math.isfinite(report_distance) or report_distance < 0.0:
            raise InvalidInputError("report_distance", report_distance, "must be a finite number >= 0 [m]")
        if posture.hand is not self.hand:
            raise InvalidInputError("posture", repr(posture), "belongs to another hand than this collision model")
        scene = self._measure(posture.q, obj, self_collision)
        results = scene.data.distanceResults
        found: list[Proximity] = []
        contacts: list[Proximity] = []
        for index in scene.object_pair_indices:
            i, d = scene.firsts[index], float(results[index].min_distance)
            is_tip = self._tip_finger.get(i) in contact_fingers
            if d > report_distance and not is_tip:
                continue
            p, q = np.array(results[index].getNearestPoint1()), np.array(results[index].getNearestPoint2())
            if scene.mesh and d <= 0.0:
                d, p, q = self._mesh_penetration(scene, i)
            item = Proximity(link=self.links[i], other=OBJECT, depth=-d, point=p, other_point=q, fingertip=is_tip)
            (contacts if is_tip else found).append(item)
        if self_collision:
            for index in scene.self_pair_indices:
                d = float(results[index].min_distance)
                if d > report_distance:
                    continue
                i, j = scene.firsts[index], scene.seconds[index]
                p, q = np.array(results[index].getNearestPoint1()), np.array(results[index].getNearestPoint2())
                found.append(Proximity(link=self.links[i], other=self.links[j], depth=-d, point=p, other_point=q))
        found.sort(key=lambda item: -item.depth)
        return CollisionReport(proximities=tuple(found), contacts=tuple(contacts), report_distance=report_distance)

    def deepest(
        self,
        values: np.ndarray,
        obj: GraspObject,
        *,
        contact_fingers: Sequence[str] = (),
        self_collision: bool = True,
    ) -> tuple[float, str, str]:
        """The deepest pair at the joint values ``values`` (model order [rad]): ``(depth [m],
        link, other)`` over every hand geometry against ``obj`` (the contact fingers' tip
        spheres left out) and, with ``self_collision``, the self pairs; depth ``> 0`` inside,
        else minus the smallest distance. No report objects are built: the sweeps' column."""
        scene = self._measure(self.hand.config(values), obj, self_collision)
        results = scene.data.distanceResults
        skip = {i for i, finger in self._tip_finger.items() if finger in contact_fingers}
        best, pair = np.inf, (-1, -1)
        indices = scene.object_pair_indices + (scene.self_pair_indices if self_collision else ())
        for index in indices:
            if scene.firsts[index] in skip and scene.seconds[index] == scene.object_index:
                continue
            d = results[index].min_distance
            if d < best:
                best, pair = d, (scene.firsts[index], scene.seconds[index])
        if pair[0] < 0:
            return -np.inf, "", ""
        i, j = pair
        if scene.mesh and j == scene.object_index and best <= 0.0:
            best = self._mesh_penetration(scene, i)[0]
        other = OBJECT if j == scene.object_index else self.links[j]
        return -float(best), self.links[i], other

    def object_clearances(
        self,
        posture: HandPosture,
        obj: GraspObject,
        *,
        exclude_fingers: Sequence[str] = (),
        within: float = np.inf,
    ) -> Clearances:
        """Signed distances of the hand's geometries to ``obj`` and their gradients in the joints.

        exclude_fingers: fingers whose tip spheres are left out (the grasp's contacts); within
        [m]: only geometries closer than this. The gradient of a distance ``d`` is
        ``-n^T J_p`` with ``n`` coal's unit normal from the link's nearest point towards the
        object's and ``J_p`` the translational Jacobian of that point taken on the link
        (``1 x n`` per geometry, per radian); for a penetration the same formula pushes the
        link out along the separating direction.
        """
        report = self.check(posture, obj, report_distance=within, self_collision=False)
        scene = self._scene(obj)
        results = scene.data.distanceResults
        by_link = {p.link: p for p in report.proximities}
        links, distances, rows = [], [], []
        for index in scene.object_pair_indices:
            i = scene.firsts[index]
            if self._tip_finger.get(i) in exclude_fingers:
                continue
            d = float(results[index].min_distance)
            if d > within or self.links[i] not in by_link:
                continue
            point = np.array(results[index].getNearestPoint1())
            normal = np.array(results[index].normal)
            J = posture.point_jacobian(self.links[i], point)[:3]
            links.append(self.links[i])
            distances.append(d)
            rows.append(-normal @ J)
        gradients = np.array(rows).reshape(-1, self.hand.n)
        return Clearances(links=tuple(links), distances=np.array(distances), gradients=gradients)

    def _mesh_penetration(self, scene: _Scene, i: int) -> tuple[float, np.ndarray, np.ndarray]:
        """Depth of geometry ``i`` into a mesh object: coal's deepest triangle contact."""
        Ta = _transform(scene.data.oMg[i].rotation, scene.data.oMg[i].translation)
        k = scene.object_index
        Tb = _transform(scene.data.oMg[k].rotation, scene.data.oMg[k].translation)
        request = coal.CollisionRequest(coal.CollisionRequestFlag.CONTACT, 64)
        result = coal.CollisionResult()
        coal.collide(self._shapes[i], Ta, scene.model.geometryObjects[k].geometry, Tb, request, result)
        if not result.isCollision():
            return 0.0, np.asarray(scene.data.oMg[i].translation), np.asarray(scene.data.oMg[k].translation)
        deepest = max(result.getContacts(), key=lambda c: c.penetration_depth)
        point = np.asarray(deepest.pos, dtype=float)
        return -abs(float(deepest.penetration_depth)), point, point


@dataclass(frozen=True, eq=False, kw_only=True)
class Clearances:
    """Signed distances of hand geometries to the object: ``links``, ``distances`` [m]
    (negative inside) and ``gradients`` (k x n) [m/rad], rows in the order of ``links``."""

    links: tuple[str, ...]
    distances: np.ndarray
    gradients: np.ndarray


@dataclass(eq=False, kw_only=True)
class _Scene:
    """A geometry model with its pairs: ``firsts``/``seconds`` the geometry indices of each
    pair; the object's pairs and the self pairs by pair index."""

    model: Any  # pin.GeometryModel
    data: Any  # pin.GeometryData
    object_index: int | None
    mesh: bool
    firsts: tuple[int, ...]
    seconds: tuple[int, ...]
    object_pair_indices: tuple[int, ...]
    self_pair_indices: tuple[int, ...]
    self_collision: bool = True


def _shape_key(obj: GraspObject) -> tuple:
    """Objects of one shape share a geometry model (only their pose changes)."""
    if isinstance(obj, Sphere):
        return ("sphere", obj.radius)
    if isinstance(obj, Box):
        return ("box", *map(float, obj.size))
    if isinstance(obj, Cylinder):
        return ("cylinder", obj.radius, obj.height)
    return ("object", id(obj))


_MODELS: weakref.WeakKeyDictionary[Hand, HandCollisionModel] = weakref.WeakKeyDictionary()


def collision_model(hand: Hand) -> HandCollisionModel:
    """The collision model of ``hand``, built on first use and kept while the hand lives."""
    model = _MODELS.get(hand)
    if model is None:
        model = _MODELS[hand] = HandCollisionModel(hand)
    return model


def check_collisions(
    posture: HandPosture,
    obj: GraspObject | None = None,
    *,
    contact_fingers: tuple[str, ...] | list[str] = (),
    report_distance: float = DEFAULT_REPORT_DISTANCE,
    self_collision: bool = True,
) -> CollisionReport:
    """Penetrations and near pairs of the hand at ``posture`` with ``obj`` and with itself.

    See :meth:`HandCollisionModel.check`; the hand's collision model is built once and reused.
    """
    return collision_model(posture.hand).check(
        posture, obj, contact_fingers=contact_fingers, report_distance=report_distance, self_collision=self_collision
    )
