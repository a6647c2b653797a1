"""The offline page of ``handgrasp view`` for a stance (Go2 standing) rendered by headless
Chromium: not blank, the robot's meshes around its base, a friction cone and a force arrow at
every foot, where the page's camera projects them. Skipped where no Chromium is found."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from tests.test_browser import BROWSER, HEIGHT, WIDTH, page_camera, screenshot

ROOT = Path(__file__).resolve().parents[1]
GO2 = ROOT / "examples" / "robots" / "go2_stand.yaml"

pytestmark = [
    pytest.mark.skipif(BROWSER is None, reason="NO BROWSER: no chromium found, the page was NOT checked in a browser"),
    pytest.mark.skipif(importlib.util.find_spec("meshcat") is None, reason="Meshcat is not installed"),
]


def test_go2_page_renders_robot_cones_and_arrows(tmp_path):
    from PIL import Image

    from handgrasp.cli import main
    from handgrasp.files.stance_document import load_stance_file
    from handgrasp.viz.stance_view import view_stance_file

    html = tmp_path / "go2.html"
    assert main(["view", str(GO2), "--html", str(html)]) == 0
    png = tmp_path / "go2.png"
    screenshot(html, png, budget_ms=15000)
    camera = page_camera(html.read_text(encoding="utf-8"))
    scene = view_stance_file(GO2).scene
    assert np.allclose(camera.target, scene.center)
    stance, _ = load_stance_file(GO2)

    image = Image.open(png).convert("RGB")
    assert image.size == (WIDTH, HEIGHT)
    rgb = np.asarray(image)
    hsv = np.asarray(image.convert("HSV")).astype(float) / 255
    hue, sat, val = hsv[..., 0] * 360, hsv[..., 1], hsv[..., 2]
    assert rgb.std() > 30 and len(np.unique(rgb.reshape(-1, 3)[::5], axis=0)) > 1000
    pane_left = 320

    def pixel(p: np.ndarray) -> tuple[int, int]:
        col, row = camera.project(np.atleast_2d(p), WIDTH - pane_left, HEIGHT)[0]
        assert 0 <= col < WIDTH - pane_left and 0 <= row < HEIGHT, "projected outside the picture"
        return int(round(col)) + pane_left, int(round(row))

    def count(mask: np.ndarray, p: np.ndarray, half: int) -> int:
        col, row = pixel(p)
        return int(mask[max(row - half, 0) : row + half + 1, max(col - half, 0) : col + half + 1].sum())

    # the robot's body at its base: grey-white meshes, unsaturated
    body = (sat < 0.25) & (val > 0.35) & (val < 0.97)
    assert count(body, stance.posture.base_pose.position, 15) > 400
    cone_colour = (hue > 180) & (hue < 215) & (sat > 0.2) & (val > 0.3)
    # green arrows (forces along the normal), seen through the translucent ground: teal, hue about 175
    force_colour = (hue > 90) & (hue < 179) & (sat > 0.3) & (val > 0.25)
    for c in scene.contacts:
        h, t1, t2, n = scene.cone_height, c.frame[:, 0], c.frame[:, 1], c.normal
        rim = [
            c.point - h * n + h * c.mu * (np.cos(a) * t1 + np.sin(a) * t2) for a in np.linspace(0, 2 * np.pi, 12, False)
        ]
        assert sum(count(cone_colour, q, 4) > 3 for q in rim) >= 8, c.label
        along = [c.point - f * scene.force_scale * c.force for f in np.linspace(0.3, 0.9, 7)]
        assert sum(count(force_colour, q, 4) > 5 for q in along) >= 2, c.label
