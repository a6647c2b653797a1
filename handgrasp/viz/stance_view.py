"""A stance drawn with Meshcat: the robot's visual meshes at its posture, the surfaces it stands
on (translucent discs), the friction cones at its contacts and the contact forces.

The cones, arrows and the task wrench are the grasp view's (:func:`~handgrasp.viz.scene.build_scene`
on the stance's spec): a cone hangs on the environment's side of its contact, apex at the
contact, so the ground is drawn translucent; the arrows are the forces of the ground on the
robot, ending at the feet; the wrench arrow sits at the centre of mass. The camera frames the
whole robot.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import geometry as geo
from .meshcat_view import DEFAULT_ASPECT, DEFAULT_FOV, ROOT, GraspView
from .scene import Glyph, GraspScene, build_scene, forces_of

#: Colour and opacity of the surfaces.
SURFACE_COLOR = 0x9AA5B1
SURFACE_OPACITY = 0.35

#: The drawn length of the largest force (the weight's, usually), as a fraction of the robot's size.
FORCE_FRACTION = 0.3

#: Default direction from the robot to the camera: from the front left, above.
STANCE_VIEW_FROM = (1.0, 0.9, 0.55)


def surface_glyphs(stance: Any, thickness: float = 0.004) -> list[Glyph]:
    """One disc per surface, centred under the robot's contacts on it, reaching past them."""
    glyphs = []
    points = np.array([c.point for c in stance.contacts])
    for name, surface in stance.surfaces.items():
        on = np.array([c.point for c in stance.contacts if c.surface == name]).reshape(-1, 3)
        if not len(on):
            continue
        centre = on.mean(axis=0)
        radius = 0.25 + float(np.linalg.norm(points - centre, axis=1).max(initial=0.0))
        n = surface.normal
        mesh = geo.cylinder_mesh(centre - thickness * n, centre, radius, segments=64)
        glyphs.append(Glyph(f"surfaces/{name}", mesh, SURFACE_COLOR, SURFACE_OPACITY))
    return glyphs


def robot_visualizer(vis: Any, robot: Any, root: str = f"{ROOT}/robot") -> Any:
    """Pinocchio's MeshcatVisualizer for the robot's visual meshes, loaded under ``root``."""
    import pinocchio as pin
    from pinocchio.visualize import MeshcatVisualizer

    dirs = [str(d) for d in robot.package_dirs] or [str(robot.urdf_path.parent)]
    visual = pin.buildGeomFromUrdf(robot.model, str(robot.urdf_path), pin.GeometryType.VISUAL, package_dirs=dirs)
    viz = MeshcatVisualizer(robot.model, None, visual)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName=root)
    return viz


def robot_points(posture: Any) -> np.ndarray:
    """The origins of every frame of the robot at the posture (world) [m]: what the camera frames."""
    model = posture.robot.model
    return np.array([posture.placement(f.name).translation for f in model.frames if f.name != "universe"])


def view_stance(
    stance: Any,
    result: Any = None,
    *,
    force_scale: float | None = None,
    view_from: Sequence[float] | None = None,
    title: str | None = None,
    error: str | None = None,
) -> GraspView:
    """Draw a :class:`~handgrasp.robot.stance.Stance` with the forces of ``result`` (a
    :class:`~handgrasp.robot.answers.StanceAnalysis`, an Analysis, a result or a contact wrench).
    Returns the :class:`~handgrasp.viz.meshcat_view.GraspView` (``save_html``, ``serve``)."""
    analysis = getattr(result, "analysis", result)
    spec = stance.to_spec()
    body = robot_points(stance.posture)
    if force_scale is None:  # the weight's arrow (the largest force) a fraction of the robot's size
        x, _, _ = forces_of(analysis, spec)
        largest = float(np.linalg.norm(spec.wrench[:3])) if spec.wrench is not None else 0.0
        if x is not None:
            largest = max(largest, float(np.linalg.norm(stance.contact_forces(x), axis=1).max()))
        if largest > 0:
            size = float(np.linalg.norm(body.max(axis=0) - body.min(axis=0)))
            force_scale = geo.nice_scale(FORCE_FRACTION * size / largest)
    scene: GraspScene = build_scene(spec, analysis, force_scale=force_scale, title=title, error=error)
    glyphs = scene.glyphs + tuple(surface_glyphs(stance))
    pts = np.vstack([body] + [g.mesh.vertices for g in scene.glyphs])
    center = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    radius = 1.15 * float(np.linalg.norm(pts - center, axis=1).max())  # frame origins: the meshes reach past them
    legend = scene.legend
    if result is not None and hasattr(result, "can_stand"):
        stand = "stands" if result.can_stand else "cannot stand"
        legend = (f"{stance.robot.name}: {stand}; {stance.mass:.4g} kg",) + legend
    scene = dataclasses.replace(scene, glyphs=glyphs, center=center, radius=radius, legend=legend)
    direction = geo._unit(np.asarray(view_from if view_from is not None else STANCE_VIEW_FROM, dtype=float))
    camera = geo.framing_camera(center, radius, direction, DEFAULT_FOV, DEFAULT_ASPECT, margin=1.0)
    view = GraspView(scene, camera=camera)
    view.hand_viz = robot_visualizer(view.visualizer, stance.robot)
    view.hand_viz.display(np.asarray(stance.posture.q))
    return view


def view_stance_file(
    path: Any, solver: str = "native", force_scale: float | None = None, view_from: Any = None
) -> GraspView:
    """The view of a stance document, analyzed with ``solver`` (no least-friction search)."""
    from pathlib import Path

    from ..core.exceptions import HandgraspError
    from ..files.stance_document import load_stance_file
    from ..robot.answers import analyze_stance

    path = Path(path)
    stance, document = load_stance_file(path)
    error = None
    result = None
    try:
        result = analyze_stance(stance, solver, friction=False, description=str(document.get("description", "")))
    except HandgraspError as err:
        error = f"the {solver} solver failed: {err}"
    else:
        if not result.answered:
            error = "not answered"
    return view_stance(stance, result, force_scale=force_scale, view_from=view_from, title=path.name, error=error)
