"""Derivatives of a hand grasp's answers with respect to the posture, and ``handgrasp improve``.

``posture_gradients`` (every answer), ``margin_gradient``, ``existence_gradient``,
``payload_gradient``, ``objective_gradient``, ``force_gradient``, ``grasp_derivatives``,
``improve_grasp``: docs/gradients.md. They import Pinocchio (through the hand layer), on first
use: importing this package (as ``handgrasp --help`` does for ``handgrasp improve``) does not.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_NAMES = {
    "ANSWERS": "answers",
    "AnswerGradient": "answers",
    "ForceGradient": "answers",
    "PostureGradients": "answers",
    "existence_gradient": "answers",
    "force_gradient": "answers",
    "margin_gradient": "answers",
    "objective_gradient": "answers",
    "payload_gradient": "answers",
    "posture_gradients": "answers",
    "GraspDerivatives": "matrix_derivatives",
    "grasp_derivatives": "matrix_derivatives",
    "ImproveResult": "improve",
    "improve_grasp": "improve",
}

__all__ = sorted(_NAMES)


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        return getattr(import_module(f"{__name__}.{_NAMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
