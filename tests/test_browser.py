"""The offline page of ``handgrasp view`` rendered by a real browser (headless Chromium with
SwiftShader), and the picture checked: not blank, the hand, the sphere, the four friction cones
and the four force arrows where the camera that the page sets projects them.

Skipped, loudly, only where no Chromium can be found (``.ci/run`` installs Debian's); set
``HANDGRASP_BROWSER`` to a Chromium or Chrome binary to use another.
"""

from __future__ import annotations

import base64
import importlib.util
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ALLEGRO = ROOT / "examples" / "allegro_sphere.yaml"
WIDTH, HEIGHT = 1200, 800


def find_browser() -> str | None:
    given = os.environ.get("HANDGRASP_BROWSER")
    if given:
        return shutil.which(given) or (given if Path(given).is_file() else None)
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


BROWSER = find_browser()
pytestmark = [
    pytest.mark.skipif(
        BROWSER is None,
        reason="NO BROWSER: no chromium found, the page was NOT checked in a browser "
        "(apt-get install chromium, or set HANDGRASP_BROWSER)",
    ),
    pytest.mark.skipif(
        importlib.util.find_spec("meshcat") is None, reason="Meshcat is not installed: pip install -e '.[viz]'"
    ),
]


def screenshot(page: Path, out: Path, budget_ms: int = 5000) -> None:
    """Headless Chromium's picture of ``page`` (flags that work in containers, offline)."""
    with tempfile.TemporaryDirectory(prefix="handgrasp-chromium-") as profile:
        args = [
            str(BROWSER),
            "--headless",
            "--no-sandbox",
            "--enable-unsafe-swiftshader",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={profile}",
            f"--window-size={WIDTH},{HEIGHT}",
            f"--virtual-time-budget={budget_ms}",
            f"--screenshot={out}",
            page.resolve().as_uri(),
        ]
        done = subprocess.run(args, capture_output=True, text=True, timeout=90)
    assert out.is_file(), f"chromium wrote no picture (exit {done.returncode}): {done.stderr[-2000:]}"


def page_camera(page: str):
    """The camera the page sets (its Meshcat commands), in the scene frame."""
    import umsgpack

    from handgrasp.viz.geometry import Camera

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page)
    cmds = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    shift = next(c for c in cmds if c["type"] == "set_transform" and c["path"] == "/meshcat/handgrasp")
    center = -np.array(shift["matrix"]).reshape(4, 4).T[:3, 3]
    props = {
        c["property"]: c["value"]
        for c in cmds
        if c["type"] == "set_property" and c["path"] == "/Cameras/default/rotated/<object>"
    }
    x, y, z = props["position"]  # three.js y-up in the camera's parent: (x, z, -y)
    return Camera(center + np.array([x, -z, y]), center, np.array([0.0, 0.0, 1.0]), props["fov"])


def test_allegro_page_renders_hand_sphere_cones_and_arrows(tmp_path):
    from PIL import Image

    from handgrasp.cli import main
    from handgrasp.core.analyze import analyze
    from handgrasp.files.grasp_file import load_grasp_file, read_document
    from handgrasp.hand.objects import object_from_dict
    from handgrasp.viz.scene import build_scene

    html = tmp_path / "allegro.html"
    assert main(["view", str(ALLEGRO), "--html", str(html)]) == 0
    png = tmp_path / "allegro.png"
    screenshot(html, png)

    camera = page_camera(html.read_text(encoding="utf-8"))
    spec = load_grasp_file(ALLEGRO)
    sphere = object_from_dict(read_document(ALLEGRO)["object"])
    scene = build_scene(spec, analyze(spec), obj=sphere)  # the drawing sizes (cone height, force scale)
    assert np.allclose(camera.target, scene.center)
    points = np.array([c["point"] for c in spec.matrices["contacts"]])
    normals = np.array([c["normal"] for c in spec.matrices["contacts"]])

    image = Image.open(png).convert("RGB")
    assert image.size == (WIDTH, HEIGHT)
    rgb = np.asarray(image)
    hsv = np.asarray(image.convert("HSV")).astype(float) / 255
    hue, sat, val = hsv[..., 0] * 360, hsv[..., 1], hsv[..., 2]

    # not blank: a picture with many colours and contrast
    assert rgb.std() > 30
    assert len(np.unique(rgb.reshape(-1, 3)[::5], axis=0)) > 1000
    pane_left = 320  # the side panel (title, legend, contact table) is 320 px wide
    panel, pane = val[:, :pane_left], val[:, pane_left:]
    assert (panel > 0.9).mean() > 0.8 and (panel < 0.4).mean() > 0.005  # a light panel with text
    # the hand: dark grey links
    assert (pane < 0.3).mean() > 0.03

    def pixel(p: np.ndarray) -> tuple[int, int]:
        col, row = camera.project(np.atleast_2d(p), WIDTH - pane_left, HEIGHT)[0]
        assert 0 <= col < WIDTH - pane_left and 0 <= row < HEIGHT, "projected outside the picture"
        return int(round(col)) + pane_left, int(round(row))

    def count(mask: np.ndarray, p: np.ndarray, half: int) -> int:
        col, row = pixel(p)
        return int(mask[max(row - half, 0) : row + half + 1, max(col - half, 0) : col + half + 1].sum())

    cone_colour = (hue > 180) & (hue < 215) & (sat > 0.2) & (val > 0.3)  # cyan, also seen through
    force_colour = (hue < 170) & (sat > 0.3) & (val > 0.3)  # green .. yellow .. red
    assert cone_colour.sum() > 5000
    for p, n, c in zip(points, normals, scene.contacts):
        # each cone: cyan around its axis, on the finger side (axis -n), and on its rim circle of
        # radius mu h at height h (a cone seen end-on has no colour at the rim's centre)
        assert count(cone_colour, p - 0.7 * scene.cone_height * n, 10) > 20
        h, t1, t2 = scene.cone_height, c.frame[:, 0], c.frame[:, 1]
        rim = [p - h * n + h * c.mu * (np.cos(a) * t1 + np.sin(a) * t2) for a in np.linspace(0, 2 * np.pi, 12, False)]
        assert sum(count(cone_colour, q, 4) > 3 for q in rim) >= 10, c.label
    for c in scene.contacts:
        # each arrow: the usage colour along its outer half (the half at the contact may lie
        # inside the translucent fingertip)
        along = [c.point - f * scene.force_scale * c.force for f in np.linspace(0.5, 1.0, 7)]
        assert sum(count(force_colour, q, 4) > 10 for q in along) >= 2, c.label
    # the sphere: translucent grey inside its silhouette
    R = camera.view_matrix()
    ring = [
        scene.reference_point + 0.8 * sphere.radius * (np.cos(a) * R[0] + np.sin(a) * R[1])
        for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)
    ]
    grey = [sat[pixel(p)[1], pixel(p)[0]] < 0.12 and 0.3 < val[pixel(p)[1], pixel(p)[0]] < 0.9 for p in ring]
    assert sum(grey) >= 6
