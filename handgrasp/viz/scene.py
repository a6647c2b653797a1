"""What a grasp view shows, as plain data: contacts, forces, glyph meshes, title and legend.

:func:`build_scene` turns a grasp (a :class:`~handgrasp.Grasp`, a
:class:`~handgrasp.core.spec.GraspSpec`, or a :class:`~handgrasp.hand.hand_grasp.HandGrasp`) and a result
(an :class:`~handgrasp.core.analyze.Analysis`, a single result, or a contact wrench ``x``) into a
:class:`GraspScene`. Nothing here imports Meshcat: :mod:`handgrasp.viz.meshcat_view` draws a
scene. Drawing conventions: :mod:`handgrasp.viz.geometry`.

Frames: everything is in the hand's base frame for hand grasps (contact points from
``spec.matrices["contacts"]``), in the grasp's own frame for plain grasps (the reference point
at the origin).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.grasp import Grasp
from ..core.spec import GraspSpec
from . import geometry as geo
from .geometry import ArrowStyle, Mesh

#: Cone height as a multiple of the largest drawn normal force (so admissible arrows fit inside).
CONE_HEIGHT_FACTOR = 1.25


@dataclass(frozen=True, eq=False)
class Glyph:
    """One mesh of the scene: ``path`` (Meshcat node under the scene root), colour 0xRRGGBB,
    opacity in (0, 1]; wireframe: its edges only."""

    path: str
    mesh: Mesh
    color: int
    opacity: float = 1.0
    wireframe: bool = False


@dataclass(frozen=True, eq=False)
class ContactView:
    """One contact as drawn: ``point`` [m] and frame ``R = [t1 t2 n]`` in the scene frame,
    its model, ``mu`` [-], ``mu_t`` [m]; the contact wrench ``x`` (contact frame) when there is
    one, its force ``f = R x[:3]`` [N] (scene frame) and cone usage (0 normal .. 1 boundary)."""

    label: str
    point: np.ndarray
    frame: np.ndarray
    model: str
    mu: float
    mu_t: float | None
    x: np.ndarray | None = None
    gap: float | None = None

    @property
    def normal(self) -> np.ndarray:
        return self.frame[:, 2]

    @property
    def force(self) -> np.ndarray | None:
        return None if self.x is None else geo.contact_force(self.frame, self.x)

    @property
    def usage(self) -> float | None:
        return None if self.x is None else geo.cone_usage(self.model, self.mu, self.mu_t, self.x)


@dataclass(frozen=True, eq=False)
class GraspScene:
    """Everything a view draws, in the scene frame (the hand's base frame for hand grasps).

    force_scale: arrow length per newton [m/N]; cone_height: axial length of the drawn cones
    [m]; length_scale: the scene's characteristic length [m] (glyph sizes follow it);
    center, radius: the sphere the camera frames [m]; hand, posture: the hand and its joint
    values (model order) when there is one; obj: the grasped object, if known.
    """

    title: str
    legend: tuple[str, ...]
    table: tuple[tuple[str, ...], ...]
    contacts: tuple[ContactView, ...]
    glyphs: tuple[Glyph, ...]
    reference_point: np.ndarray
    wrench: np.ndarray | None
    force_kind: str
    force_scale: float
    cone_height: float
    length_scale: float
    center: np.ndarray
    radius: float
    hand: Any = None
    posture: np.ndarray | None = None
    obj: Any = None
    failed: bool = False
    collisions: Any = None

    def points_of_interest(self) -> np.ndarray:
        """Contact points, cone axes and rims, arrow middles and tails: what the camera should see."""
        pts = [self.reference_point]
        for c in self.contacts:
            pts.append(c.point)
            pts.append(c.point - 0.5 * self.cone_height * c.normal)
            pts.append(c.point - self.cone_height * c.normal)
            f = c.force
            if f is not None:
                pts.append(c.point - 0.5 * self.force_scale * f)
                pts.append(c.point - self.force_scale * f)
        return np.array(pts)


# ---------------------------------------------------------------------------------------------
# Forces out of results


def forces_of(result: Any, spec: GraspSpec | None) -> tuple[np.ndarray | None, str, str]:
    """``(x, kind, status)`` from an Analysis, a result, a vector ``x`` or None.

    kind: ``optimal`` (optimization force), ``internal`` (force-closure internal force, when no
    wrench is asked), ``feasible`` (an existence force when optimization gave none), ``given``
    (a vector), ``none``. status: a one-line summary for the title.
    """
    from ..core.analyze import Analysis
    from ..core.results import CapacityResult, ExistenceResult, ForceClosureResult, OptimizationResult

    if result is None:
        return None, "none", ""
    if isinstance(result, Analysis):
        fc, ex, opt = result.force_closure, result.existence, result.optimization
        parts = [f"force closure: {'yes' if fc.has_force_closure else 'no'} (t* = {fc.margin:.3g})"]
        if ex is not None:
            parts.append(f"force existence: {'yes' if ex.feasible else 'no'} ({ex.status})")
        if opt is not None:
            parts.append(f"optimization: {opt.status}")
        status = ", ".join(parts)
        if opt is not None and opt.force is not None:
            return np.asarray(opt.force, dtype=float), "optimal", status
        if ex is not None and ex.force is not None and ex.feasible:
            return np.asarray(ex.force, dtype=float), "feasible", status
        if ex is None and fc.internal_force is not None:
            return np.asarray(fc.internal_force, dtype=float), "internal", status
        return None, "none", status
    if isinstance(result, OptimizationResult):
        kind = "optimal" if result.force is not None else "none"
        return _maybe(result.force), kind, f"optimization: {result.status}"
    if isinstance(result, ExistenceResult):
        kind = "feasible" if result.force is not None and result.feasible else "none"
        x = _maybe(result.force) if result.feasible else None
        return x, kind, f"force existence: {'yes' if result.feasible else 'no'} ({result.status})"
    if isinstance(result, ForceClosureResult):
        x = _maybe(result.internal_force)
        return (
            x,
            ("internal" if x is not None else "none"),
            (f"force closure: {'yes' if result.has_force_closure else 'no'} (t* = {result.margin:.3g})"),
        )
    if isinstance(result, CapacityResult):
        return (
            _maybe(result.force),
            ("feasible" if result.force is not None else "none"),
            (f"capacity: {result.capacity:.4g} ({result.status})"),
        )
    x = np.asarray(result, dtype=float)
    if x.ndim != 1:
        raise TypeError(f"result must be an Analysis, a result or a contact wrench vector, got {type(result).__name__}")
    return x, "given", ""


def _maybe(x: Any) -> np.ndarray | None:
    return None if x is None else np.asarray(x, dtype=float)


FORCE_WORDS = {
    "optimal": "optimal contact forces (MAXDET)",
    "internal": "internal forces of the force-closure margin (sum of normal forces = 1 N)",
    "feasible": "a feasible contact force (no optimum)",
    "given": "contact forces",
    "none": "",
}


# ---------------------------------------------------------------------------------------------
# Building the scene


def _as_spec(grasp: Any) -> tuple[GraspSpec, Any, Any]:
    """``(spec, posture or None, obj or None)`` from a Grasp, GraspSpec or HandGrasp."""
    if isinstance(grasp, GraspSpec):
        return grasp, None, None
    if isinstance(grasp, Grasp):
        return GraspSpec(grasp), None, None
    from ..hand.hand_grasp import HandGrasp

    if isinstance(grasp, HandGrasp):
        return grasp.to_spec(), grasp.posture, grasp.object
    raise TypeError(f"grasp must be a Grasp, a GraspSpec or a HandGrasp, got {type(grasp).__name__}")


def contact_views(spec: GraspSpec, x: np.ndarray | None = None) -> tuple[tuple[ContactView, ...], np.ndarray]:
    """The contacts in the scene frame and the reference point [m].

    Hand specs give base-frame points in ``matrices["contacts"]``; a plain grasp's frame is
    the scene frame, with the reference point at the origin.
    """
    grasp = spec.grasp
    extra = spec.matrices.get("contacts") if isinstance(spec.matrices, Mapping) else None
    if x is not None and x.shape != (grasp.m,):
        raise ValueError(f"the contact wrench has {x.size} components, the grasp needs m = {grasp.m}")
    parts = grasp.split(x) if x is not None else [None] * grasp.k
    out = []
    origin = np.zeros(3)
    for i, (c, xi) in enumerate(zip(grasp.contacts, parts)):
        info = extra[i] if extra is not None and i < len(extra) else {}
        point = np.asarray(info.get("point", c.position), dtype=float)
        if "point" in info:
            origin = point - c.position
        label = str(info.get("finger", info.get("name", i)))  # hand documents: the finger; stances: the contact
        gap = info.get("gap")
        out.append(ContactView(label, point, c.frame, c.model, c.mu, c.mu_t, xi, gap))
    return tuple(out), origin


def contact_glyphs(
    contacts: Sequence[ContactView],
    force_scale: float,
    cone_height: float,
    length: float,
    prefix: str = "",
) -> list[Glyph]:
    """Cone, rim, contact marker, torsion ring and arc, force arrow of each contact."""
    glyphs = []
    style = ArrowStyle.for_length_scale(length)
    rim_tube = 0.012 * length
    for i, c in enumerate(contacts):
        name = f"{prefix}contacts/{i}_{_safe(c.label)}"
        half = math.atan(c.mu)
        out = -c.normal  # drawn on the finger's side
        glyphs.append(Glyph(f"{name}/cone", geo.cone_mesh(c.point, out, half, cone_height), geo.CONE_COLOR, 0.3))
        glyphs.append(
            Glyph(
                f"{name}/rim",
                geo.ring_mesh(c.point + cone_height * out, out, cone_height * c.mu, rim_tube),
                geo.CONE_COLOR,
            )
        )
        glyphs.append(Glyph(f"{name}/point", geo.sphere_mesh(c.point, 0.04 * length, 8, 16), 0x202020))
        if c.mu_t is not None and c.model != "pcwf":
            lift = c.point + 0.02 * length * out  # just off the surface, in the tangent plane
            glyphs.append(
                Glyph(f"{name}/torsion_ring", geo.ring_mesh(lift, c.normal, c.mu_t, 0.5 * rim_tube), geo.CONE_COLOR)
            )
        if c.x is None:
            continue
        usage = c.usage
        assert usage is not None
        color = geo.usage_color(usage)
        f = c.force
        assert f is not None
        arrow = geo.arrow_mesh(c.point - force_scale * f, c.point, style)
        if len(arrow.vertices):
            glyphs.append(Glyph(f"{name}/force", arrow, color))
        if c.mu_t is not None and c.model != "pcwf" and c.x[2] > 0:
            fraction = min(abs(float(c.x[3])) / (c.mu_t * float(c.x[2])), 1.0)
            if fraction > 1e-3:
                sweep = math.copysign(2 * math.pi * fraction, float(c.x[3]))
                lift = c.point + 0.02 * length * out
                arc = geo.ring_mesh(lift, c.normal, c.mu_t, 1.6 * rim_tube, 0.0, sweep)
                glyphs.append(Glyph(f"{name}/torsion", arc, color))
    return glyphs


def wrench_glyphs(reference: np.ndarray, wrench: np.ndarray, force_scale: float, length: float) -> list[Glyph]:
    """Arrows of the object wrench ``F = (f, tau)`` at the reference point: the force at the
    force scale, the moment at ``force_scale / length`` [m per N m]."""
    style = ArrowStyle.for_length_scale(length)
    glyphs = []
    f, tau = np.asarray(wrench[:3], dtype=float), np.asarray(wrench[3:], dtype=float)
    if np.linalg.norm(f) > 0:
        glyphs.append(
            Glyph("wrench/force", geo.arrow_mesh(reference, reference + force_scale * f, style), geo.WRENCH_COLOR)
        )
    if np.linalg.norm(tau) > 0:
        glyphs.append(
            Glyph(
                "wrench/moment",
                geo.arrow_mesh(reference, reference + force_scale / length * tau, style),
                geo.MOMENT_COLOR,
            )
        )
    return glyphs


def bounding_sphere(point_sets: Sequence[np.ndarray], fallback: float) -> tuple[np.ndarray, float]:
    """Centre of the bounding box of the points and the radius about it that holds them all."""
    P = np.vstack([np.asarray(p, dtype=float).reshape(-1, 3) for p in point_sets] + [np.zeros((0, 3))])
    if not len(P):
        return np.zeros(3), fallback
    center = 0.5 * (P.min(axis=0) + P.max(axis=0))
    radius = float(np.linalg.norm(P - center, axis=1).max())
    return center, (radius if radius > 0 else fallback)


def _safe(label: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "_-." else "_" for ch in label)


def length_scale_of(points: np.ndarray, obj: Any = None) -> float:
    """The scene's characteristic length [m]: the bounding radius of the contacts about their
    centroid, or of the object when larger."""
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    L = float(np.linalg.norm(P - P.mean(axis=0), axis=1).max(initial=0.0)) if len(P) else 0.0
    if obj is not None:
        try:
            lo, hi = obj.to_trimesh().bounds
            L = max(L, 0.5 * float(np.linalg.norm(hi - lo)) / math.sqrt(3))
        except Exception:  # an object without a mesh: the contacts alone
            pass
    return L if L > 0 else 1.0


def object_glyphs(obj: Any, contacts: Sequence[ContactView], reference: np.ndarray, length: float) -> list[Glyph]:
    """The object (its mesh), or for plain grasps a sphere through the contacts when they lie on
    one, and a small marker at the reference point."""
    glyphs = []
    if obj is not None:
        mesh = obj.to_trimesh()
        glyphs.append(Glyph("object", Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)), geo.OBJECT_COLOR, 0.45))
    elif contacts:
        fit = geo.sphere_through_contacts(np.array([c.point for c in contacts]), np.array([c.normal for c in contacts]))
        if fit is not None:
            glyphs.append(Glyph("object", geo.sphere_mesh(fit[0], fit[1], 32, 64), geo.OBJECT_COLOR, 0.45))
    glyphs.append(Glyph("reference_point", geo.sphere_mesh(reference, 0.05 * length, 8, 16), geo.MARKER_COLOR))
    return glyphs


def drawing_sizes(
    contacts: Sequence[ContactView],
    obj: Any = None,
    wrench: np.ndarray | None = None,
    force_scale: float | None = None,
    cone_height: float | None = None,
) -> tuple[float, float, float]:
    """``(length_scale, force_scale, cone_height)`` [m, m/N, m] for these contacts: given
    values are checked, missing ones chosen (see :func:`build_scene`)."""
    points = np.array([c.point for c in contacts]).reshape(-1, 3)
    L = length_scale_of(points, obj)
    forces = np.array([c.force for c in contacts if c.force is not None]).reshape(-1, 3)
    if wrench is not None:
        forces = np.vstack([forces, np.asarray(wrench, dtype=float)[:3]])
    if force_scale is None:
        force_scale = geo.default_force_scale(forces, L)
    elif not (force_scale > 0 and math.isfinite(force_scale)):
        raise ValueError(f"force_scale must be a finite number > 0 [m/N], got {force_scale}")
    if cone_height is None:
        top = max([float(c.x[2]) for c in contacts if c.x is not None and c.x[2] > 0], default=0.0)
        cone_height = CONE_HEIGHT_FACTOR * force_scale * top if top > 0 else 0.6 * L
    elif not (cone_height > 0 and math.isfinite(cone_height)):
        raise ValueError(f"cone_height must be a finite number > 0 [m], got {cone_height}")
    return L, float(force_scale), float(cone_height)


def build_scene(
    grasp: Any,
    result: Any = None,
    *,
    hand: Any = None,
    posture: Any = None,
    obj: Any = None,
    force_scale: float | None = None,
    cone_height: float | None = None,
    title: str | None = None,
    error: str | None = None,
) -> GraspScene:
    """The scene of ``grasp`` (Grasp, GraspSpec or HandGrasp) with the forces of ``result``.

    result: an :class:`~handgrasp.core.analyze.Analysis` (optimal forces, else the internal force of
    the force-closure margin when no wrench is asked), a single result, a contact wrench ``x``
    (m numbers, contact frames), or None (cones only). hand, posture: the hand and its posture
    (HandPosture, mapping or vector; default ``spec.matrices["posture"]``); obj: the object;
    force_scale: arrow length per newton [m/N] (default: the largest force about 0.7 times the
    scene's length, rounded to 1, 2, 5 x 10^k); cone_height: axial cone length [m] (default
    1.25 times the largest normal force at the force scale, so that every admissible arrow
    lies inside its cone); title: the page's title (default the source file); error: a
    failure to state in the title (the view is still drawn).
    """
    spec, hand_posture, hand_obj = _as_spec(grasp)
    if hand_posture is not None:
        hand = hand_posture.hand if hand is None else hand
        posture = hand_posture if posture is None else posture
    obj = hand_obj if obj is None else obj
    x, kind, status = forces_of(result, spec)
    contacts, reference = contact_views(spec, x)
    if obj is not None:
        reference = np.asarray(obj.pose.position, dtype=float)
    L, force_scale, cone_height = drawing_sizes(contacts, obj, spec.wrench, force_scale, cone_height)
    glyphs = object_glyphs(obj, contacts, reference, L)
    glyphs += contact_glyphs(contacts, force_scale, cone_height, L)
    if spec.wrench is not None:
        glyphs += wrench_glyphs(reference, spec.wrench, force_scale, L)

    values = None
    collisions = None
    marked: list[Glyph] = []  # penetrating links: drawn, but not framed by the camera (they are on the hand)
    if hand is not None:
        if posture is None:
            posture = spec.matrices.get("posture") if isinstance(spec.matrices, Mapping) else None
        if posture is None:
            raise ValueError("a hand needs a posture (give posture=, or a spec with matrices['posture'])")
        values = np.asarray(hand.values(posture), dtype=float)
        fingers = [c.label for c in contacts if c.label in hand.fingertips]
        marked, collisions = collision_glyphs(hand, values, obj, fingers)

    head = title if title is not None else (Path(spec.source).name if spec.source else "grasp")
    summary = [s for s in (f"NOT ANALYZED: {error}" if error else "", status) if s]
    legend = ([spec.description] if spec.description else []) + legend_lines(
        kind, force_scale, cone_height, L, contacts, spec.wrench
    )
    legend += collision_lines(collisions)
    points = np.array([c.point for c in contacts]).reshape(-1, 3)
    center, radius = bounding_sphere([g.mesh.vertices for g in glyphs] + [points], L)
    glyphs += marked
    return GraspScene(
        title=head + (" | " + " | ".join(summary) if summary else ""),
        legend=tuple(legend),
        table=contact_table(contacts),
        contacts=contacts,
        glyphs=tuple(glyphs),
        reference_point=reference,
        wrench=None if spec.wrench is None else np.asarray(spec.wrench, dtype=float),
        force_kind=kind,
        force_scale=force_scale,
        cone_height=cone_height,
        length_scale=L,
        center=center,
        radius=radius,
        hand=hand,
        posture=values,
        obj=obj,
        failed=bool(error),
        collisions=collisions,
    )


def collision_glyphs(hand: Any, values: np.ndarray, obj: Any, fingers: Sequence[str]) -> tuple[list[Glyph], Any]:
    """Red wireframes of the collision geometry of every hand link that penetrates the object or
    another link at the posture, and the :class:`~handgrasp.hand.collisions.CollisionReport`."""
    from ..hand.collisions import check_collisions, collision_model

    posture = hand.at(values, check_limits=False)
    report = check_collisions(posture, obj, contact_fingers=tuple(fingers))
    model = collision_model(hand)
    glyphs = []
    for link in dict.fromkeys(name for p in report.penetrations for name in (p.link, p.other) if name != "object"):
        vertices, faces = model.link_mesh(posture, link)
        if len(faces):
            mesh = Mesh(vertices, faces)
            glyphs.append(Glyph(f"collisions/{_safe(link)}", mesh, geo.COLLISION_COLOR, wireframe=True))
    return glyphs, report


def collision_lines(report: Any) -> list[str]:
    """One legend line for the penetrating pairs (none when the posture is free of them)."""
    if report is None or not report.penetrations:
        return []
    pairs = ", ".join(f"{p.link} in {p.other} by {p.depth * 1000:.2f} mm" for p in report.penetrations)
    return [f"Red wireframes: link collision geometry that penetrates (not a valid grasp as posed): {pairs}."]


def legend_lines(
    kind: str,
    scale: float,
    cone_height: float,
    length: float,
    contacts: Sequence[ContactView],
    wrench: np.ndarray | None = None,
) -> list[str]:
    """What the colours and sizes mean, one sentence a line."""
    lines = []
    if kind != "none":
        lines.append(f"Arrows: {FORCE_WORDS[kind]}, each ending at its contact; {geo.describe_force_scale(scale)}.")
        lines.append(
            "Arrow colour: cone usage, 0 along the normal (green), 0.5 (yellow), 1 on the cone (red); magenta: outside."
        )
    else:
        lines.append("No contact forces to draw.")
    lines.append(
        "Cyan cones: friction cones, apex at the contact, drawn on the finger's side (axis -n), "
        f"half-angle atan(mu), {geo.format_length(cone_height)} high."
    )
    if any(c.model != "pcwf" for c in contacts):
        lines.append("Cyan rings: torsional friction length mu_t, true size; arc: |x4| / (mu_t x3) of a turn.")
    if wrench is not None:
        moment = np.linalg.norm(np.asarray(wrench, dtype=float)[3:]) > 0
        lines.append(
            "Purple arrow at the reference point (dark dot): object wrench force F = G x, same scale"
            + (f"; violet: its moment, 1 N m = {geo.format_length(scale / length)}" if moment else "")
            + "."
        )
    return lines


def contact_table(contacts: Sequence[ContactView]) -> tuple[tuple[str, ...], ...]:
    """Rows (header first): contact, model, mu, mu_t [mm], |f| [N], normal x3 [N], cone usage
    (and gap [mm] when a contact is off the surface)."""
    gaps = any(c.gap is not None and abs(c.gap) > 1e-6 for c in contacts)
    header = ("contact", "model", "mu", "mu_t [mm]", "|f| [N]", "x3 [N]", "usage") + (("gap [mm]",) if gaps else ())
    rows = [header]
    for c in contacts:
        f = c.force
        row: tuple[str, ...] = (
            c.label,
            c.model,
            f"{c.mu:g}",
            f"{c.mu_t * 1000:.3g}" if c.mu_t is not None else "-",
            f"{np.linalg.norm(f):.3g}" if f is not None else "-",
            f"{c.x[2]:.3g}" if c.x is not None else "-",
            f"{c.usage:.2f}" if c.x is not None else "-",
        )
        if gaps:
            row += (f"{(c.gap or 0.0) * 1000:.3g}",)
        rows.append(row)
    return tuple(rows)
