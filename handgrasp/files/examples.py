"""The example grasps of the paper's Sec. 5, shipped with the package (``handgrasp demo``).

The files live in ``handgrasp/data/grasps/``, a copy of ``examples/grasps/`` of the source
checkout that a test keeps identical, so that ``handgrasp demo`` and these functions work
from an installed wheel.

>>> from handgrasp.files.examples import example_grasp_names, example_grasp_path
>>> example_grasp_names()[:2]
('four_finger_box', 'three_finger_antipodal')
>>> example_grasp_path("two_finger_sfce").name
'two_finger_sfce.json'
"""

from __future__ import annotations

from pathlib import Path

from ..core.exceptions import InvalidInputError

#: The packaged example grasp files.
EXAMPLE_GRASPS = Path(__file__).resolve().parent.parent / "data" / "grasps"


def example_grasp_names() -> tuple[str, ...]:
    """Names of the example grasps, sorted (``four_finger_box``, ``two_finger_sfce``, ...)."""
    return tuple(sorted(p.stem for p in EXAMPLE_GRASPS.glob("*.json")))


def example_grasp_path(name: str) -> Path:
    """The packaged grasp file of example ``name`` (see :func:`example_grasp_names`)."""
    path = EXAMPLE_GRASPS / f"{name}.json"
    if not path.is_file():
        raise InvalidInputError("name", name, f"no such example grasp; known: {', '.join(example_grasp_names())}")
    return path
