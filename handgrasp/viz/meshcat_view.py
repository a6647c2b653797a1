"""Meshcat views of grasps: the hand's meshes (Pinocchio's MeshcatVisualizer), the object,
friction cones and contact forces, live (a local Meshcat server) or as one offline HTML page.

A view is first recorded in process (:class:`SceneRecorder`, a stand-in for Meshcat's server
window: no server, no port), so that :meth:`GraspView.static_html` needs nothing running;
:meth:`GraspView.serve` starts Meshcat's server and replays the recording into it.

The scene is drawn under the node ``/meshcat/handgrasp``, moved so that the framed centre is
Meshcat's origin, around which the camera orbits (Meshcat's orbit controls always aim at the
origin).
"""

from __future__ import annotations

import base64
import contextlib
import html as html_lib
import io
import math
import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

try:
    with warnings.catch_warnings():  # meshcat 0.3 imports zmq.eventloop.ioloop, deprecated in pyzmq 17
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
        import meshcat.geometry as mg
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node, walk
except ImportError as err:  # pragma: no cover - exercised only without the extra
    from ..core.exceptions import SolverNotAvailableError

    raise SolverNotAvailableError("handgrasp.viz needs Meshcat: pip install 'handgrasp[viz]' (meshcat>=0.3)") from err

from . import geometry as geo
from .geometry import Camera
from .scene import Glyph, GraspScene, build_scene, contact_glyphs, contact_views, forces_of

ROOT = "handgrasp"
#: Width / height of the viewer the default camera frames for (the 3D pane of a 1200 x 800 page
#: beside its side panel).
DEFAULT_ASPECT = 880 / 800
DEFAULT_FOV = 40.0
BACKGROUND = ([1.0, 1.0, 1.0], [0.80, 0.83, 0.88])


# ---------------------------------------------------------------------------------------------
# Recording Meshcat commands without a server


class SceneRecorder:
    """Keeps Meshcat commands in a scene tree exactly as Meshcat's server does, in process.

    Has the methods of ``meshcat.visualizer.ViewerWindow`` that drawing needs (``send``,
    ``get_scene``), so ``meshcat.Visualizer(window=SceneRecorder())`` draws into it.
    """

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.web_url = "(recorded in process: no server)"
        self.count = 0

    def send(self, command: Any) -> None:
        data = command.lower()
        self.record(data["type"], data["path"], umsgpack.packb(data))

    def record(self, kind: str, path_text: str, packed: bytes) -> None:
        path = [p for p in path_text.split("/") if p]
        self.count += 1
        if kind == "set_transform":
            find_node(self.tree, path).transform = packed
        elif kind == "set_object":
            node = find_node(self.tree, path)
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(packed)
        elif kind == "set_animation":
            find_node(self.tree, path).animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:
            raise ValueError(f"unknown Meshcat command {kind!r}")

    def packed_commands(self) -> list[bytes]:
        """The scene as Meshcat's server would send it to a new browser, in that order."""
        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                out.append(node.animation)
        return out

    def get_scene(self) -> str:
        return static_page(self.packed_commands())

    def get_image(self) -> Any:  # pragma: no cover - needs a browser
        raise RuntimeError("a recorded scene has no browser to take a picture: save_html() and open it")


#: Width of the page's side panel (title, legend, contact table) [CSS px].
PANEL_WIDTH = 320


def static_page(
    commands: Sequence[bytes],
    title: str = "MeshCat",
    legend: Sequence[str] = (),
    table: Sequence[Sequence[str]] = (),
    panel_width: int = PANEL_WIDTH,
) -> str:
    """A self-contained HTML page (Meshcat's viewer inlined) that draws ``commands``, with a
    side panel of ``panel_width`` px on the left for the title, legend and contact table (none
    when all three are empty: then the viewer fills the page)."""
    viewer_js = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"
    js = viewer_js.read_text(encoding="utf-8")
    calls = "".join(
        'fetch("data:application/octet-binary;base64,{}")\n'
        "    .then(res => res.arrayBuffer())\n"
        "    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));\n".format(
            base64.b64encode(c).decode("ascii")
        )
        for c in commands
    )
    esc = html_lib.escape
    panel = ""
    if not (legend or table) and title == "MeshCat":
        panel_width = 0
    else:
        items = "".join(f"<li>{esc(line)}</li>" for line in legend)
        rows = ""
        if table:
            head = "".join(f"<th>{esc(cell)}</th>" for cell in table[0])
            body = "".join("<tr>" + "".join(f"<td>{esc(cell)}</td>" for cell in row) + "</tr>" for row in table[1:])
            rows = f"<table><tr>{head}</tr>{body}</table>"
        panel = f'<div id="handgrasp-panel"><h1>{esc(title)}</h1><ul>{items}</ul>{rows}</div>'
    # Meshcat's own page (meshcat/servers/zmqserver.py), the viewer beside a side panel.
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{esc(title)}</title></head>
<body>
{panel}
<div id="meshcat-pane"></div>
<script>
{js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{calls}
</script>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ position: absolute; left: {panel_width}px; top: 0; width: calc(100vw - {panel_width}px);
  height: 100vh; overflow: hidden; }}
#handgrasp-panel {{ position: absolute; left: 0; top: 0; width: {panel_width - 16}px; height: 100vh;
  overflow: auto; padding: 0 8px; background: #f4f5f7; font: 12px/1.35 sans-serif; color: #111; }}
#handgrasp-panel h1 {{ font-size: 13px; margin: 8px 0 4px 0; word-wrap: break-word; }}
#handgrasp-panel ul {{ margin: 0; padding-left: 1.1em; }}
#handgrasp-panel li {{ margin-bottom: 3px; }}
#handgrasp-panel table {{ border-collapse: collapse; margin-top: 6px; font-size: 11px; }}
#handgrasp-panel th, #handgrasp-panel td {{ padding: 1px 4px; text-align: right; border-bottom: 1px solid #ccd; }}
#handgrasp-panel th:first-child, #handgrasp-panel td:first-child {{ text-align: left; }}
</style>
<script id="embedded-json"></script>
</body>
</html>
"""


# ---------------------------------------------------------------------------------------------
# Drawing


def _material(color: int, opacity: float, wireframe: bool = False) -> Any:
    if wireframe:
        return mg.MeshBasicMaterial(color=color, wireframe=True, wireframeLinewidth=2)
    if opacity < 1.0:
        return mg.MeshLambertMaterial(color=color, opacity=opacity, transparent=True, depthWrite=False)
    return mg.MeshLambertMaterial(color=color)


def draw_glyph(vis: Any, glyph: Glyph) -> None:
    if not len(glyph.mesh.faces):
        return
    geometry = mg.TriangularMeshGeometry(glyph.mesh.vertices, glyph.mesh.faces)
    vis[glyph.path].set_object(geometry, _material(glyph.color, glyph.opacity, glyph.wireframe))


#: Opacity of the fingertip links' meshes, so that the forces at their contacts show through.
FINGERTIP_OPACITY = 0.3


def hand_visualizer(
    vis: Any, hand: Any, root: str = f"{ROOT}/hand", fingertip_opacity: float = FINGERTIP_OPACITY
) -> Any:
    """Pinocchio's MeshcatVisualizer for ``hand``'s visual meshes, loaded under ``root``; the
    meshes attached to the fingertip frames are drawn with ``fingertip_opacity``."""
    import pinocchio as pin
    from pinocchio.visualize import MeshcatVisualizer

    package_dirs = [str(d) for d in hand.package_dirs] or [str(hand.urdf_path.parent)]
    visual = pin.buildGeomFromUrdf(hand.model, str(hand.urdf_path), pin.GeometryType.VISUAL, package_dirs=package_dirs)
    tips = {hand.model.getFrameId(t.frame) for t in hand.fingertips.values()}
    for g in visual.geometryObjects:
        if g.parentFrame in tips and fingertip_opacity < 1.0:
            color = np.array(g.meshColor, dtype=float)
            color[3] = fingertip_opacity
            g.meshColor = color
    viz = MeshcatVisualizer(hand.model, None, visual)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName=root)
    return viz


def set_camera(vis: Any, camera: Camera, center: np.ndarray) -> None:
    """Meshcat's default camera at ``camera`` (scene frame), the scene drawn shifted by
    ``-center`` so that the orbit target (Meshcat's origin) is ``camera.target``."""
    eye = np.asarray(camera.eye, dtype=float) - np.asarray(center, dtype=float)
    vis["/Cameras/default"].set_transform(np.eye(4))
    node = vis["/Cameras/default/rotated/<object>"]
    # the camera's parent "rotated" turns three.js' y-up into z-up: (x, y, z) -> (x, z, -y)
    node.set_property("position", [float(eye[0]), float(eye[2]), float(-eye[1])])
    node.set_property("fov", float(camera.fov))
    distance = float(np.linalg.norm(eye))
    node.set_property("near", max(distance / 200.0, 1e-4))
    node.set_property("far", 100.0 * distance)


def _set_stage(vis: Any) -> None:
    vis["/Background"].set_property("top_color", BACKGROUND[0])
    vis["/Background"].set_property("bottom_color", BACKGROUND[1])
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)


class GraspView:
    """A grasp drawn with Meshcat: :meth:`static_html`, :meth:`save_html`, :meth:`serve`.

    scene: the :class:`~handgrasp.viz.scene.GraspScene` drawn; camera: the camera set (scene
    frame); visualizer: the ``meshcat.Visualizer`` drawn into (in process until
    :meth:`serve`); hand_viz: Pinocchio's MeshcatVisualizer of the hand (or None).
    """

    def __init__(
        self,
        scene: GraspScene,
        camera: Camera | None = None,
        view_from: Sequence[float] | None = None,
        aspect: float = DEFAULT_ASPECT,
    ) -> None:
        self.scene = scene
        self.recorder = SceneRecorder()
        self.visualizer = meshcat.Visualizer(window=self.recorder)
        self.live: Any = None
        vis = self.visualizer
        _set_stage(vis)
        vis[ROOT].set_transform(_translation(-scene.center))
        self.hand_viz = None
        if scene.hand is not None and scene.posture is not None:
            self.hand_viz = hand_visualizer(vis, scene.hand)
            self.hand_viz.display(scene.hand.config(scene.posture))
        for glyph in scene.glyphs:
            draw_glyph(vis[ROOT], glyph)
        if camera is None:
            direction = view_from if view_from is not None else default_view_direction(scene)
            camera = geo.framing_camera(scene.center, scene.radius, direction, DEFAULT_FOV, aspect)
        self.camera = camera
        set_camera(vis, camera, scene.center)

    @property
    def title(self) -> str:
        return self.scene.title

    def static_html(self) -> str:
        """The view as one self-contained HTML page (no internet needed), with a legend."""
        return static_page(self.recorder.packed_commands(), self.scene.title, self.scene.legend, self.scene.table)

    def save_html(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`static_html` to ``path``; an unwritable path raises OSError."""
        path = Path(path)
        path.write_text(self.static_html(), encoding="utf-8")
        return path

    def serve(self, open_browser: bool = False, zmq_url: str | None = None) -> str:
        """Start Meshcat's server (or use the one at ``zmq_url``), send it the scene, and
        return the URL to open. The server lives as long as this Python process."""
        if self.live is None:
            with contextlib.redirect_stdout(io.StringIO()):  # Meshcat prints the URL: we return it
                self.live = meshcat.Visualizer(zmq_url=zmq_url)
        replay(self.recorder, self.live)
        if open_browser:
            self.live.open()
        return str(self.live.url())

    def __repr__(self) -> str:
        return f"GraspView({self.scene.title!r}, {len(self.scene.contacts)} contacts)"


def replay(recorder: SceneRecorder, vis: Any) -> None:
    """Send a recorded scene to a live Meshcat visualizer."""
    window = vis.window
    for packed in recorder.packed_commands():
        data = umsgpack.unpackb(packed)
        window.zmq_socket.send_multipart([data["type"].encode("utf-8"), data.get("path", "").encode("utf-8"), packed])
        window.zmq_socket.recv()


def _translation(t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = t
    return T


# ---------------------------------------------------------------------------------------------
# The camera's direction


def hand_surface_samples(
    hand: Any, values: np.ndarray, count: int = 10000, seed: int = 0, skip_fingertips: bool = True
) -> tuple[np.ndarray, float]:
    """Points spread over the hand's visual meshes at the posture (base frame), and their
    typical spacing [m]; without the fingertip links' meshes (drawn translucent, they hide
    nothing) when ``skip_fingertips``."""
    import trimesh

    scene = hand.trimesh_scene(values)
    tips = {t.frame for t in hand.fingertips.values()} if skip_fingertips else set()
    parents = scene.graph.transforms.parents
    meshes = []
    for node in scene.graph.nodes_geometry:
        if parents.get(node) in tips:
            continue
        T, name = scene.graph[node]
        mesh = scene.geometry[name].copy()
        mesh.apply_transform(T)
        meshes.append(mesh)
    mesh = trimesh.util.concatenate(meshes)
    points, _ = trimesh.sample.sample_surface(mesh, count, seed=seed)
    return np.asarray(points), math.sqrt(float(mesh.area) / count)


def default_view_direction(scene: GraspScene) -> np.ndarray:
    """The direction (towards the camera) from which most contacts, cone rims and arrow
    tails are not hidden behind the hand (:func:`~handgrasp.viz.geometry.least_occluded_direction`);
    without a hand, a view from above at an angle."""
    fallback = geo._unit(np.array([1.0, -0.8, 0.9]))
    if scene.hand is None or scene.posture is None or not scene.contacts:
        return fallback
    try:
        occluders, spacing = hand_surface_samples(scene.hand, scene.posture)
    except Exception:  # no meshes to sample: the fallback view
        return fallback
    distance = scene.radius / math.sin(math.radians(DEFAULT_FOV) / 2)
    return geo.least_occluded_direction(
        scene.points_of_interest(),
        occluders,
        lateral_tolerance=1.5 * spacing,
        depth_tolerance=0.05 * scene.length_scale,
        max_depth=distance,
        axes=np.array([c.normal for c in scene.contacts]),
    )


# ---------------------------------------------------------------------------------------------
# The public functions


def view_grasp(
    grasp: Any,
    result: Any = None,
    *,
    hand: Any = None,
    posture: Any = None,
    obj: Any = None,
    html: str | os.PathLike[str] | None = None,
    serve: bool = False,
    open_browser: bool = False,
    force_scale: float | None = None,
    cone_height: float | None = None,
    view_from: Sequence[float] | None = None,
    title: str | None = None,
    error: str | None = None,
) -> GraspView:
    """Draw a grasp with Meshcat; write it as offline HTML (``html=``) and/or serve it live.

    grasp: a :class:`~handgrasp.Grasp`, :class:`~handgrasp.core.spec.GraspSpec` or HandGrasp;
    result: an Analysis, a result or a contact wrench ``x``; hand, posture, obj, force_scale
    [m/N], cone_height [m], title, error: as in :func:`~handgrasp.viz.scene.build_scene`;
    view_from: direction from the grasp to the camera (default: the view least hidden by the
    hand); html: write the offline page there; serve: also start Meshcat's server on localhost
    and send it the scene (its address: ``view.live.url()``), open_browser: and open it.
    """
    scene = build_scene(
        grasp,
        result,
        hand=hand,
        posture=posture,
        obj=obj,
        force_scale=force_scale,
        cone_height=cone_height,
        title=title,
        error=error,
    )
    view = GraspView(scene, view_from=view_from)
    if html is not None:
        view.save_html(html)
    if serve:
        view.serve(open_browser=open_browser)
    return view


def animate_postures(
    hand: Any,
    postures: Sequence[Any],
    forces: Sequence[Any] | None = None,
    *,
    grasps: Sequence[Any] | None = None,
    obj: Any = None,
    fps: float = 4.0,
    force_scale: float | None = None,
    cone_height: float | None = None,
    view_from: Sequence[float] | None = None,
    title: str = "posture sweep",
    html: str | os.PathLike[str] | None = None,
    repetitions: int = 1,
    object_poses: Sequence[np.ndarray] | None = None,
) -> GraspView:
    """A sequence of hand postures as a Meshcat animation, one frame per posture at ``fps``
    frames per second, with the contacts and forces of each frame; exportable to HTML.

    hand: a :class:`~handgrasp.hand.model.Hand`; postures: one per frame (HandPosture, mapping joint
    name -> value, or a vector in model order); grasps: None, or one per frame: None (no
    contacts in that frame) or a GraspSpec / HandGrasp / Grasp whose contacts are drawn (hand
    specs carry base-frame points; a plain grasp is placed at ``obj``'s reference point);
    forces: None, or one per frame: None or what :func:`~handgrasp.viz.scene.forces_of` takes
    (an Analysis, a result, a contact wrench ``x``); obj: the object, drawn fixed, or moving
    through ``object_poses`` (None, or one 4 x 4 pose of its frame per frame, base frame). The force
    scale [m/N] and cone height [m] are common to all frames (chosen from all of them when not
    given). The hand's links move smoothly between postures; each frame's cones and arrows
    show from its time to the next. ``html`` writes the page; ``view.serve()`` shows it live.
    """
    from .scene import (
        ContactView,
        _as_spec,
        bounding_sphere,
        contact_table,
        drawing_sizes,
        legend_lines,
        object_glyphs,
    )

    frames = len(postures)
    if frames == 0:
        raise ValueError("animate_postures needs at least one posture")
    for name, seq in (("grasps", grasps), ("forces", forces), ("object_poses", object_poses)):
        if seq is not None and len(seq) != frames:
            raise ValueError(f"{name} has {len(seq)} entries for {frames} postures")
    if forces is not None and grasps is None:
        raise ValueError("forces need grasps: the contacts they act at, one per frame")
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    values = [np.asarray(hand.values(p), dtype=float) for p in postures]

    per_frame: list[tuple[ContactView, ...]] = []
    for i in range(frames):
        g = None if grasps is None else grasps[i]
        if g is None:
            per_frame.append(())
            continue
        spec = _as_spec(g)[0]
        x = forces_of(forces[i], spec)[0] if forces is not None else None
        contacts = contact_views(spec, x)[0]
        if obj is not None and "contacts" not in spec.matrices:  # a plain grasp: about obj's reference point
            shift = np.asarray(obj.pose.position, dtype=float)
            contacts = tuple(
                ContactView(c.label, c.point + shift, c.frame, c.model, c.mu, c.mu_t, c.x, c.gap) for c in contacts
            )
        per_frame.append(contacts)

    every = [c for cs in per_frame for c in cs]
    L, force_scale, cone_height = drawing_sizes(every, obj, None, force_scale, cone_height)
    reference = np.asarray(obj.pose.position, dtype=float) if obj is not None else np.zeros(3)
    glyphs = object_glyphs(obj, [], reference, L) if obj is not None else []
    frame_glyphs = [
        contact_glyphs(cs, force_scale, cone_height, L, prefix=f"frames/{i}/") for i, cs in enumerate(per_frame)
    ]
    point_sets = [g.mesh.vertices for g in glyphs] + [g.mesh.vertices for gs in frame_glyphs for g in gs]
    if not any(len(p) for p in point_sets):  # nothing but the hand: frame its first posture
        point_sets = [np.asarray(hand.trimesh_scene(values[0]).bounds)]
    center, radius = bounding_sphere(point_sets, L)
    kind = "given" if forces is not None else "none"
    legend = [f"{frames} postures at {fps:g} per second: Open Controls > Animations to play, pause, scrub."]
    legend += legend_lines(kind, force_scale, cone_height, L, every)
    scene = GraspScene(
        title=title,
        legend=tuple(legend),
        table=contact_table(per_frame[0]) if per_frame[0] else (),
        contacts=per_frame[0],
        glyphs=tuple(glyphs),
        reference_point=reference,
        wrench=None,
        force_kind=kind,
        force_scale=force_scale,
        cone_height=cone_height,
        length_scale=L,
        center=center,
        radius=radius,
        hand=hand,
        posture=values[0],
        obj=obj,
    )
    view = GraspView(scene, view_from=view_from)
    vis = view.visualizer[ROOT]
    for i, gs in enumerate(frame_glyphs):
        for glyph in gs:
            draw_glyph(vis, glyph)
        if i and gs:
            vis[f"frames/{i}"].set_property("visible", False)
    anim = _posture_animation(view, hand, values, fps, [bool(gs) for gs in frame_glyphs])
    if object_poses is not None and obj is not None:
        _object_animation(anim, view, [g.path for g in glyphs], object_poses, fps)
    view.visualizer.set_animation(anim, play=True, repetitions=repetitions)
    if html is not None:
        view.save_html(html)
    return view


def _posture_animation(
    view: GraspView, hand: Any, values: Sequence[np.ndarray], fps: float, has_glyphs: Sequence[bool]
) -> Any:
    """Meshcat animation: the hand's link meshes through the postures, and the per-frame glyph
    groups shown one at a time."""
    import pinocchio as pin
    from meshcat.animation import Animation, AnimationClip, AnimationTrack

    anim = Animation(default_framerate=fps)
    root_path = view.visualizer[ROOT].path
    viz = view.hand_viz
    if viz is not None:
        model, data = viz.model, viz.data
        gmodel, gdata = viz.visual_model, viz.visual_data
        tracks: dict[str, dict[str, AnimationTrack]] = {}
        for frame, v in enumerate(values):
            pin.forwardKinematics(model, data, hand.config(v))
            pin.updateGeometryPlacements(model, data, gmodel, gdata)
            for g in gmodel.geometryObjects:
                M = gdata.oMg[gmodel.getGeometryId(g.name)]
                q = pin.Quaternion(M.rotation)
                t = tracks.setdefault(
                    g.name,
                    {
                        "position": AnimationTrack("position", "vector3"),
                        "quaternion": AnimationTrack("quaternion", "quaternion"),
                    },
                )
                t["position"].set_property(frame, [float(a) for a in M.translation])
                t["quaternion"].set_property(frame, [float(q.x), float(q.y), float(q.z), float(q.w)])
        for g in gmodel.geometryObjects:
            path = view.visualizer[viz.getViewerNodeName(g, pin.GeometryType.VISUAL)].path
            clip = AnimationClip(fps=fps)
            clip.tracks = tracks[g.name]
            scale = [float(s) for s in g.meshScale]
            if scale != [1.0, 1.0, 1.0]:
                clip.tracks["scale"] = AnimationTrack("scale", "vector3", [0], [scale])
            anim.clips[path] = clip
    n = len(values)
    for i in range(n):
        if not has_glyphs[i]:
            continue
        keys_t, keys_v = [], []
        if i > 0:
            keys_t.append(0)
            keys_v.append(False)
        keys_t.append(i)
        keys_v.append(True)
        if i + 1 < n:
            keys_t.append(i + 1)
            keys_v.append(False)
        clip = AnimationClip(fps=fps)
        clip.tracks = {"visible": AnimationTrack("visible", "boolean", keys_t, keys_v)}
        anim.clips[root_path.append(f"frames/{i}")] = clip
    return anim


def _object_animation(
    anim: Any, view: GraspView, paths: Sequence[str], poses: Sequence[np.ndarray], fps: float
) -> None:
    """Clips that move the object's glyphs (drawn at the first pose) through ``poses``: the
    transform ``T_k T_0^-1`` per frame."""
    import pinocchio as pin
    from meshcat.animation import AnimationClip, AnimationTrack

    T0_inv = np.linalg.inv(np.asarray(poses[0], dtype=float))
    position = AnimationTrack("position", "vector3")
    quaternion = AnimationTrack("quaternion", "quaternion")
    for frame, T in enumerate(poses):
        M = np.asarray(T, dtype=float) @ T0_inv
        q = pin.Quaternion(M[:3, :3])
        position.set_property(frame, [float(a) for a in M[:3, 3]])
        quaternion.set_property(frame, [float(q.x), float(q.y), float(q.z), float(q.w)])
    root = view.visualizer[ROOT]
    for path in paths:
        clip = AnimationClip(fps=fps)
        clip.tracks = {"position": position, "quaternion": quaternion}
        anim.clips[root[path].path] = clip


__all__ = [
    "GraspView",
    "SceneRecorder",
    "animate_postures",
    "replay",
    "set_camera",
    "static_page",
    "view_grasp",
]
