"""Visual inspection (handgrasp.viz): the geometry checked numerically, the Meshcat scene as
recorded commands, the offline page, the live server, animations, the ``view`` command.

The browser itself is in tests/test_browser.py.
"""

from __future__ import annotations

import base64
import importlib.util
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from handgrasp import Contact, Grasp
from handgrasp.core.cones import cone_inequality
from handgrasp.viz import geometry as geo
from handgrasp.viz.scene import build_scene, contact_views, forces_of

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
ALLEGRO = EXAMPLES / "allegro_sphere.yaml"
RNG = np.random.default_rng(20240611)
HAVE_MESHCAT = importlib.util.find_spec("meshcat") is not None
needs_meshcat = pytest.mark.skipif(not HAVE_MESHCAT, reason="Meshcat is not installed: pip install -e '.[viz]'")


def random_unit(rng=RNG) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def angle(a: np.ndarray, b: np.ndarray) -> float:
    return math.acos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1))


# ---------------------------------------------------------------------------------------------
# Geometry, numerically


@pytest.mark.parametrize("seed", range(5))
def test_cone_mesh_has_its_apex_axis_half_angle_and_height(seed):
    rng = np.random.default_rng(seed)
    apex, axis = rng.normal(size=3), random_unit(rng)
    mu, height = rng.uniform(0.1, 1.5), rng.uniform(0.01, 2.0)
    cone = geo.cone_mesh(apex, axis, math.atan(mu), height)
    assert np.allclose(cone.vertices[0], apex)
    rim = cone.vertices[1:] - apex
    assert np.allclose(rim @ axis, height, atol=1e-12)  # the base is a plane at the height
    for v in rim:  # every generator at half-angle atan(mu) from the axis
        assert angle(v, axis) == pytest.approx(math.atan(mu), abs=1e-12)
    assert np.allclose(np.linalg.norm(rim - np.outer(rim @ axis, axis), axis=1), mu * height)
    assert np.allclose(rim.mean(axis=0), height * axis, atol=1e-12)  # a circle about the axis
    assert cone.faces.max() < len(cone.vertices)


def test_frame_with_axis_is_right_handed_and_orthonormal():
    for _ in range(20):
        a = random_unit()
        R = geo.frame_with_axis(a)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        assert np.allclose(R[:, 2], a)


@pytest.mark.parametrize("seed", range(5))
def test_arrow_runs_from_tail_to_tip(seed):
    rng = np.random.default_rng(seed)
    tail, head = rng.normal(size=3), rng.normal(size=3)
    style = geo.ArrowStyle(0.01, 0.03, 0.1)
    arrow = geo.arrow_mesh(tail, head, style)
    d = (head - tail) / np.linalg.norm(head - tail)
    along = (arrow.vertices - tail) @ d
    assert along.min() == pytest.approx(0.0, abs=1e-12)
    assert along.max() == pytest.approx(np.linalg.norm(head - tail))
    assert np.any(np.all(np.isclose(arrow.vertices, head), axis=1))  # the tip is a vertex
    radial = np.linalg.norm((arrow.vertices - tail) - np.outer(along, d), axis=1)
    assert radial.max() == pytest.approx(min(style.head_radius, style.head_radius), rel=1e-9)


def test_short_arrow_and_zero_arrow():
    style = geo.ArrowStyle(0.01, 0.03, 0.1)
    short = geo.arrow_mesh([0, 0, 0], [0, 0, 0.05], style)
    assert short.vertices[:, 2].min() == pytest.approx(0.0) and short.vertices[:, 2].max() == pytest.approx(0.05)
    assert len(geo.arrow_mesh([1, 2, 3], [1, 2, 3], style).vertices) == 0


def test_ring_and_arc_lie_on_their_circle():
    center, axis = np.array([0.1, -0.2, 0.3]), random_unit()
    ring = geo.ring_mesh(center, axis, 0.005, 0.0005)
    rel = ring.vertices - center
    height = rel @ axis
    radial = np.linalg.norm(rel - np.outer(height, axis), axis=1)
    # every vertex on the tube: distance to the centre circle = the tube radius
    assert np.allclose(np.hypot(radial - 0.005, height), 0.0005, atol=1e-12)
    arc = geo.ring_mesh(center, axis, 0.005, 0.0005, 0.0, math.pi / 2)
    R = geo.frame_with_axis(axis)
    spine = arc.vertices.reshape(-1, 12, 3).mean(axis=1) - center  # ring centres of the tube
    angles = np.arctan2(spine @ R[:, 1], spine @ R[:, 0])
    assert angles.min() == pytest.approx(0.0, abs=1e-9) and angles.max() == pytest.approx(math.pi / 2)


def test_sphere_mesh_radius():
    s = geo.sphere_mesh([1, 2, 3], 0.5)
    assert np.allclose(np.linalg.norm(s.vertices - [1, 2, 3], axis=1), 0.5)


def test_cone_usage_is_one_on_the_boundary_and_matches_the_cone_inequality():
    rng = np.random.default_rng(3)
    for model in ("pcwf", "sfce", "sfcl"):
        mu_t = None if model == "pcwf" else 0.05
        contact = Contact([0, 0, 1], [0, 0, -1], model, mu=0.4, mu_t=mu_t)
        assert geo.cone_usage(model, 0.4, mu_t, [0, 0, 3] + ([0] if mu_t else [])) == 0.0
        for _ in range(50):
            x = rng.normal(size=contact.dim)
            x[2] = abs(x[2]) + 0.1
            u = geo.cone_usage(model, contact.mu, contact.mu_t, x)
            inside = cone_inequality(contact, x) <= 0
            assert (u <= 1 + 1e-12) == inside
            # scaling the normal component by u puts the force on the boundary
            y = x.copy()
            y[2] *= u
            assert geo.cone_usage(model, contact.mu, contact.mu_t, y) == pytest.approx(1.0)
            assert cone_inequality(contact, y) == pytest.approx(0.0, abs=1e-9)
    assert geo.cone_usage("pcwf", 0.5, None, [1, 0, 0]) == math.inf  # tangential only: outside
    assert geo.cone_usage("pcwf", 0.5, None, [0, 0, 0]) == 0.0


def test_usage_colours():
    assert geo.usage_color(0.0) == 0x1A9850
    assert geo.usage_color(0.5) == 0xF0C000
    assert geo.usage_color(1.0) == 0xD7191C
    assert geo.usage_color(1.01) == geo.OUTSIDE_COLOR == geo.usage_color(math.inf)
    reds = [geo.usage_color(u) >> 16 for u in np.linspace(0, 0.5, 6)]
    assert reds == sorted(reds)  # towards yellow, red grows


def test_force_scale_is_round_and_fits_the_scene():
    for top, L in ((4.8, 0.04), (10.0, 1.0), (0.3, 0.2), (123.0, 0.5)):
        s = geo.default_force_scale(np.array([[0, 0, top]]), L)
        mantissa = s / 10 ** math.floor(math.log10(s))
        assert round(mantissa, 9) in (1.0, 2.0, 2.5, 5.0)
        assert 0.7 * L / 2 <= s * top <= 0.7 * L * (1 + 1e-12)
    assert geo.describe_force_scale(0.005) == "1 N = 5 mm (200 N/m)"
    assert geo.describe_force_scale(0.1) == "1 N = 10 cm (10 N/m)"


def test_sphere_through_contacts():
    P = np.array([[0, 0, 1.0], [0, 0, -1.0], [1, 0, 0]])
    c, r = geo.sphere_through_contacts(P + [1, 2, 3], -P)
    assert np.allclose(c, [1, 2, 3]) and r == pytest.approx(1.0)
    box = np.array([[0.1, 0, 0], [-0.1, 0, 0], [0, 0.05, 0.02]])
    assert geo.sphere_through_contacts(box, np.array([[-1, 0, 0], [1, 0, 0], [0, -1, 0]])) is None


def test_camera_projection_and_framing():
    center, radius = np.array([0.08, 0.0, 0.06]), 0.07
    cam = geo.framing_camera(center, radius, [1, -1, 0.5], fov=40, aspect=1.1)
    px = cam.project(center[None], 880, 800)[0]
    assert np.allclose(px, [440, 400])
    # the framed sphere's silhouette fits in the picture
    R = cam.view_matrix()
    ring = center + radius * (
        np.outer(np.cos(np.linspace(0, 6.28, 50)), R[0]) + np.outer(np.sin(np.linspace(0, 6.28, 50)), R[1])
    )
    pix = cam.project(ring, 880, 800)
    assert pix[:, 0].min() > 0 and pix[:, 0].max() < 880 and pix[:, 1].min() > 0 and pix[:, 1].max() < 800
    # z is up in the picture, and a point behind the camera has no pixel
    above = cam.project((center + [0, 0, 0.01])[None], 880, 800)[0]
    assert above[1] < 400
    assert np.isnan(cam.project((cam.eye + (cam.eye - center))[None], 880, 800)).all()


def test_least_occluded_direction_avoids_a_wall():
    # a wall of occluders on the +x side of the points: the camera goes elsewhere
    y, z = np.meshgrid(np.linspace(-1, 1, 60), np.linspace(-1, 1, 60))
    wall = np.column_stack([np.full(y.size, 0.5), y.ravel(), z.ravel()])
    points = np.array([[0.0, 0, 0], [0, 0.1, 0]])
    d = geo.least_occluded_direction(points, wall, 0.05, 0.01, prefer=[1, 0, 0.2])
    assert geo.visible_fraction(points, wall, d, 0.05, 0.01) == 1.0
    assert d[0] < 0.5
    assert geo.visible_fraction(points, wall, np.array([1.0, 0, 0]), 0.05, 0.01) == 0.0


# ---------------------------------------------------------------------------------------------
# The scene as data


def two_finger() -> Grasp:
    return Grasp(
        (
            Contact([0, 0, 1], [0, 0, -1], "sfce", mu=0.5, mu_t=0.1),
            Contact([0, 0, -1], [0, 0, 1], "sfce", mu=0.5, mu_t=0.1),
        )
    )


def glyph(scene, suffix):
    found = [g for g in scene.glyphs if g.path.endswith(suffix)]
    assert found, f"no glyph ending in {suffix}: {[g.path for g in scene.glyphs]}"
    return found


def test_scene_cones_sit_on_the_contacts_on_the_finger_side():
    grasp = two_finger()
    x = np.array([0.3, -0.2, 4.0, 0.1, -0.1, 0.2, 3.0, -0.05])
    scene = build_scene(grasp, x, cone_height=0.4)
    cones = glyph(scene, "/cone")
    assert len(cones) == 2
    for c, g in zip(grasp.contacts, cones):
        v = g.mesh.vertices
        assert np.allclose(v[0], c.position)  # apex at the contact
        axis = (v[1:] - v[0]).mean(axis=0)
        assert np.allclose(axis / np.linalg.norm(axis), -c.normal)  # opens out of the object
        assert np.allclose(np.linalg.norm(axis), 0.4)
        for w in v[1:]:
            assert angle(w - v[0], -c.normal) == pytest.approx(math.atan(c.mu))
    rings = glyph(scene, "/torsion_ring")
    for c, g in zip(grasp.contacts, rings):
        rel = g.mesh.vertices - g.mesh.vertices.mean(axis=0)
        radial = np.linalg.norm(rel - np.outer(rel @ c.normal, c.normal), axis=1)
        assert 0.5 * (radial.min() + radial.max()) == pytest.approx(c.mu_t, rel=1e-6)  # true size


def test_scene_force_arrows_end_at_the_contacts_at_the_stated_scale():
    grasp = two_finger()
    x = np.array([0.3, -0.2, 4.0, 0.1, -0.1, 0.2, 3.0, -0.05])
    scene = build_scene(grasp, x, force_scale=0.05)
    assert scene.force_scale == 0.05
    assert any("1 N = 5 cm (20 N/m)" in line for line in scene.legend)
    for c, xi, g in zip(grasp.contacts, grasp.split(x), glyph(scene, "/force")):
        f = c.frame @ xi[:3]
        d = f / np.linalg.norm(f)
        along = (g.mesh.vertices - c.position) @ d
        assert along.max() == pytest.approx(0.0, abs=1e-12)  # the tip at the contact point
        assert along.min() == pytest.approx(-0.05 * np.linalg.norm(f))  # length = |f| x scale
        assert g.color == geo.usage_color(geo.cone_usage(c.model, c.mu, c.mu_t, xi))
    # the torsion arc covers |x4| / (mu_t x3) of a turn
    arcs = glyph(scene, "/torsion")
    assert len(arcs) == 2


def test_default_cone_height_holds_every_admissible_arrow():
    grasp = two_finger()
    x = np.array([0.3, -0.2, 4.0, 0.1, -0.1, 0.2, 3.0, -0.05])
    scene = build_scene(grasp, x)
    assert scene.cone_height == pytest.approx(1.25 * scene.force_scale * 4.0)
    for c, g in zip(scene.contacts, glyph(scene, "/force")):
        tail_depth = (g.mesh.vertices - c.point) @ (-c.normal)
        assert tail_depth.max() <= scene.cone_height


def test_wrench_arrow_at_the_reference_point():
    spec_grasp = two_finger()
    from handgrasp.core.spec import GraspSpec

    spec = GraspSpec(spec_grasp, wrench=np.array([0, 0, 2.0, 0, 0, 0]))
    scene = build_scene(spec, np.array([0, 0, 1.0, 0, 0, 0, 3.0, 0]), force_scale=0.1)
    (arrow,) = glyph(scene, "wrench/force")
    z = arrow.mesh.vertices[:, 2]
    assert z.min() == pytest.approx(0.0) and z.max() == pytest.approx(0.2)
    assert not [g for g in scene.glyphs if g.path == "wrench/moment"]
    # a sphere through the two contacts stands in for the object
    (obj,) = glyph(scene, "object")
    assert np.allclose(np.linalg.norm(obj.mesh.vertices, axis=1), 1.0)


def test_forces_of_results():
    from handgrasp.core.analyze import analyze
    from handgrasp.files.grasp_file import load_grasp_file

    spec = load_grasp_file(EXAMPLES / "grasps" / "two_finger_sfce.json")
    result = analyze(spec)
    x, kind, status = forces_of(result, spec)
    assert kind == "optimal" and np.allclose(x, result.optimization.force)
    assert "force closure: yes" in status
    x, kind, _ = forces_of(result.force_closure, spec)
    assert kind == "internal" and np.allclose(x, result.force_closure.internal_force)
    assert forces_of(None, spec)[:2] == (None, "none")
    no_wrench = type(spec)(spec.grasp)
    x, kind, _ = forces_of(analyze(no_wrench), no_wrench)
    assert kind == "internal"


def test_hand_spec_contacts_are_in_the_base_frame():
    from handgrasp.files.grasp_file import load_grasp_file

    spec = load_grasp_file(ALLEGRO)
    contacts, origin = contact_views(spec)
    assert np.allclose(origin, [0.08, 0.0, 0.06])
    for c, info in zip(contacts, spec.matrices["contacts"]):
        assert c.label == info["finger"]
        assert np.allclose(c.point, info["point"])
        assert np.allclose(c.frame, info["frame"])


# ---------------------------------------------------------------------------------------------
# Meshcat: recorded commands, the page, the server, animations


def commands(view) -> list[dict]:
    import umsgpack

    return [umsgpack.unpackb(c) for c in view.recorder.packed_commands()]


def page_commands(page: str) -> list[dict]:
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


@pytest.fixture(scope="module")
def allegro_view():
    from handgrasp.viz.command import view_file

    return view_file(ALLEGRO)


@needs_meshcat
def test_allegro_view_draws_hand_object_cones_forces(allegro_view):
    view = allegro_view
    objects = {c["path"] for c in commands(view) if c["type"] == "set_object"}
    hand = [p for p in objects if "/handgrasp/hand/visuals/" in p]
    assert len(hand) == 21  # every visual mesh of the Allegro URDF
    assert "/meshcat/handgrasp/object" in objects
    for kind in ("cone", "rim", "force", "torsion_ring"):
        assert len([p for p in objects if "/contacts/" in p and p.endswith("/" + kind)]) == 4, kind
    assert "/meshcat/handgrasp/wrench/force" in objects
    assert view.scene.force_kind == "optimal"
    assert "force closure: yes" in view.scene.title


@needs_meshcat
def test_allegro_camera_frames_the_grasp(allegro_view):
    view = allegro_view
    cam, scene = view.camera, view.scene
    distance = np.linalg.norm(cam.eye - cam.target)
    assert distance < 10 * scene.radius < 1.0  # hand-sized, not Meshcat's metres-away default
    props = [c for c in commands(view) if c["type"] == "set_property" and c["path"].endswith("rotated/<object>")]
    position = next(c["value"] for c in props if c["property"] == "position")
    eye = cam.eye - scene.center  # the scene is drawn shifted by -center
    assert np.allclose(position, [eye[0], eye[2], -eye[1]])
    shift = next(c for c in commands(view) if c["type"] == "set_transform" and c["path"] == "/meshcat/handgrasp")
    assert np.allclose(np.array(shift["matrix"]).reshape(4, 4).T[:3, 3], -scene.center)
    # every contact projects inside the picture (the 880 x 800 pane of a 1200 x 800 page)
    pix = cam.project(np.array([c.point for c in scene.contacts]), 880, 800)
    assert np.all((pix > 0) & (pix < [880, 800]))


@needs_meshcat
def test_static_page_is_self_contained(allegro_view, tmp_path):
    out = allegro_view.save_html(tmp_path / "a.html")
    page = out.read_text(encoding="utf-8")
    assert "<title>allegro_sphere.yaml | force closure: yes" in page
    assert "1 N = 2.5 mm (400 N/m)" in page
    assert "MeshCat.Viewer" in page and "http://" not in page.split("<script>")[0]
    assert not re.search(r"<script[^>]+src=", page)  # nothing fetched from elsewhere
    assert len(page_commands(page)) == len(allegro_view.recorder.packed_commands())


@needs_meshcat
def test_view_grasp_api_with_a_plain_grasp(tmp_path):
    from handgrasp.viz import view_grasp

    x = np.array([0.3, -0.2, 4.0, 0.1, -0.1, 0.2, 3.0, -0.05])
    view = view_grasp(two_finger(), x, html=tmp_path / "g.html", title="two fingers")
    assert (tmp_path / "g.html").stat().st_size > 100_000
    assert view.scene.title == "two fingers"
    assert view.scene.hand is None
    objects = {c["path"] for c in commands(view) if c["type"] == "set_object"}
    assert not [p for p in objects if "/hand/" in p]


@needs_meshcat
def test_serve_starts_meshcat_and_sends_the_scene():
    import urllib.request

    from handgrasp.viz import view_grasp

    view = view_grasp(two_finger(), np.array([0, 0, 1.0, 0, 0, 0, 1.0, 0]))
    try:
        url = view.serve()
        assert url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=10) as response:
            assert b"meshcat" in response.read().lower()
        # the server holds the scene: the page it would save has our commands
        served = page_commands(view.live.static_html())
        assert len(served) == len(view.recorder.packed_commands())
    finally:
        if view.live is not None and view.live.window.server_proc is not None:
            view.live.window.server_proc.kill()
            view.live.window.server_proc.wait()


@needs_meshcat
def test_animate_postures(tmp_path):
    from handgrasp.files.grasp_file import load_grasp_file, read_document
    from handgrasp.hand.hand_grasp import grasp_at_posture
    from handgrasp.hand.model import Hand
    from handgrasp.hand.objects import object_from_dict
    from handgrasp.viz import animate_postures

    spec = load_grasp_file(ALLEGRO)
    doc = read_document(ALLEGRO)
    hand, obj = Hand.from_name("allegro_right_hand"), object_from_dict(doc["object"])
    q1 = hand.values(spec.matrices["posture"])
    q0 = hand.clip(np.zeros(hand.n))
    postures = [q0 + t * (q1 - q0) for t in (0.0, 0.5, 1.0)]
    grasps = [grasp_at_posture(hand.at(q), obj, doc["contacts"], tolerance=1.0) for q in postures]
    x = np.tile([0.0, 0.0, 2.0, 0.0], 4)
    view = animate_postures(hand, postures, [None, None, x], grasps=grasps, obj=obj, html=tmp_path / "s.html")
    (anim,) = [c for c in commands(view) if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    link = next(p for p in clips if p.endswith("/visuals/link_3.0_tip_0"))
    tracks = {t["name"]: t for t in clips[link]["tracks"]}
    assert [k["time"] for k in tracks[".position"]["keys"]] == [0, 1, 2]
    assert np.allclose(
        tracks[".position"]["keys"][0]["value"], hand.at(postures[0]).placement("link_3.0_tip").translation
    )
    frames = sorted(p for p in clips if "/frames/" in p)
    assert len(frames) == 3
    last = {t["name"]: t for t in clips[frames[2]]["tracks"]}[".visible"]["keys"]
    assert [(k["time"], k["value"]) for k in last] == [(0, False), (2, True)]
    objects = {c["path"] for c in commands(view) if c["type"] == "set_object"}
    assert len([p for p in objects if "/frames/2/" in p and p.endswith("/force")]) == 4
    assert not [p for p in objects if "/frames/0/" in p and p.endswith("/force")]
    assert "set_animation" in json.dumps([c["type"] for c in page_commands((tmp_path / "s.html").read_text())])
    with pytest.raises(ValueError, match="forces need grasps"):
        animate_postures(hand, postures, [None] * 3)


# ---------------------------------------------------------------------------------------------
# The command line


def run_cli(capsys, *argv):
    from handgrasp.cli import main

    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@needs_meshcat
@pytest.mark.parametrize("name", ["two_finger_sfce.json", "four_finger_box.json"])
def test_view_writes_html_for_plain_files(capsys, tmp_path, name):
    out = tmp_path / "v.html"
    code, stdout, err = run_cli(capsys, "view", str(EXAMPLES / "grasps" / name), "--html", str(out))
    assert code == 0, err
    assert out.stat().st_size > 100_000
    assert stdout.startswith(f"wrote {out}: {name} | force closure:")


@needs_meshcat
def test_view_of_a_hand_file_that_cannot_be_set_up_still_draws(capsys, tmp_path):
    import yaml

    doc = yaml.safe_load(ALLEGRO.read_text())
    doc["ik"] = False  # the fingertips are then off the sphere
    bad = tmp_path / "apart.yaml"
    bad.write_text(yaml.safe_dump(doc))
    out = tmp_path / "apart.html"
    code, stdout, err = run_cli(capsys, "view", str(bad), "--html", str(out))
    assert code == 0
    assert "NOT ANALYZED: contacts[" in stdout and "beyond the contact tolerance" in stdout
    assert err.startswith("handgrasp: warning:") and len(err.strip().splitlines()) == 1
    page = out.read_text()
    assert "<title>apart.yaml | NOT ANALYZED" in page
    paths = {c["path"] for c in page_commands(page) if c["type"] == "set_object"}
    assert len([p for p in paths if "/hand/visuals/" in p]) == 21
    assert len([p for p in paths if p.endswith("/cone")]) == 4
    assert "gap [mm]" in page


@needs_meshcat
def test_view_of_an_infeasible_grasp_states_it(capsys, tmp_path):
    doc = json.loads((EXAMPLES / "grasps" / "two_finger_pcwf.json").read_text())
    doc["wrench"] = [0, 0, 0, 0, 0, 5.0]  # a moment about the axis: point contacts cannot
    f = tmp_path / "inf.json"
    f.write_text(json.dumps(doc))
    code, stdout, _ = run_cli(capsys, "view", str(f), "--html", str(tmp_path / "i.html"))
    assert code == 0
    assert "force existence: no (infeasible)" in stdout


@needs_meshcat
@pytest.mark.parametrize("where", ["missing-folder", "directory"])
def test_view_to_an_unwritable_path_is_one_line_exit_2(capsys, tmp_path, where):
    target = tmp_path / "no" / "such" / "a.html" if where == "missing-folder" else tmp_path
    code, stdout, err = run_cli(
        capsys, "view", str(EXAMPLES / "grasps" / "two_finger_sfce.json"), "--html", str(target)
    )
    assert code == 2
    assert stdout == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith(f"handgrasp: error: --html {target}: cannot write")


@needs_meshcat
def test_view_of_a_missing_file_is_exit_2(capsys, tmp_path):
    code, _, err = run_cli(capsys, "view", str(tmp_path / "nothing.json"), "--html", str(tmp_path / "a.html"))
    assert code == 2 and "no such file" in err and len(err.strip().splitlines()) == 1


# ---------------------------------------------------------------------------------------------
# Optional dependency


def test_import_handgrasp_does_not_import_meshcat():
    code = (
        "import sys, handgrasp, handgrasp.viz, handgrasp.viz.command, handgrasp.viz.geometry, handgrasp.cli\n"
        "handgrasp.cli._parser()\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('meshcat', 'zmq', 'tornado'))\n"
        "assert not bad, bad\n"
        "print('ok')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


def test_view_help_lists_the_options(capsys):
    with pytest.raises(SystemExit):
        run_cli(capsys, "view", "--help")
    out = capsys.readouterr().out
    for option in ("--html", "--serve", "--force-scale", "--view-from", "--solver"):
        assert option in out
