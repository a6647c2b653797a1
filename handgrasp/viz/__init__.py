"""Visual inspection of grasps with Meshcat (the optional ``viz`` extra).

Importing this package costs nothing: the names below load their module, and Meshcat, on first
use. Pure-NumPy geometry (cones, arrows, colours, camera) is in :mod:`handgrasp.viz.geometry`,
the scene as data in :mod:`handgrasp.viz.scene`, the Meshcat drawing in
:mod:`handgrasp.viz.meshcat_view`.

>>> import tempfile, pathlib
>>> from handgrasp.core.analyze import analyze
>>> from handgrasp.files.examples import example_grasp_path
>>> from handgrasp.files.grasp_file import load_grasp_file
>>> from handgrasp.viz import view_grasp
>>> spec = load_grasp_file(example_grasp_path("two_finger_sfce"))
>>> page = pathlib.Path(tempfile.mkdtemp()) / "two_finger.html"
>>> view = view_grasp(spec, analyze(spec), html=page)   # the offline page
>>> page.read_text().startswith("<")
True
>>> url = view.serve()   # live Meshcat on localhost  # doctest: +SKIP
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_LAZY = {
    "view_grasp": "handgrasp.viz.meshcat_view",
    "animate_postures": "handgrasp.viz.meshcat_view",
    "GraspView": "handgrasp.viz.meshcat_view",
    "SceneRecorder": "handgrasp.viz.meshcat_view",
    "build_scene": "handgrasp.viz.scene",
    "GraspScene": "handgrasp.viz.scene",
    "ContactView": "handgrasp.viz.scene",
    "Glyph": "handgrasp.viz.scene",
    "view_file": "handgrasp.viz.command",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'handgrasp.viz' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])


__all__ = sorted(_LAZY)
