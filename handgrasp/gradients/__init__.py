"""Derivatives of a hand grasp's answers with respect to the posture, and ``handgrasp improve``.

``posture_gradients`` (every answer), ``margin_gradient``, ``existence_gradient``,
``payload_gradient``, ``objective_gradient``, ``force_gradient``: docs/gradients.md.
Imports Pinocchio (through the hand layer).
"""

from .answers import (
    ANSWERS,
    AnswerGradient,
    ForceGradient,
    PostureGradients,
    existence_gradient,
    force_gradient,
    margin_gradient,
    objective_gradient,
    payload_gradient,
    posture_gradients,
)
from .grasp_derivatives import GraspDerivatives, grasp_derivatives

__all__ = [
    "ANSWERS",
    "AnswerGradient",
    "ForceGradient",
    "GraspDerivatives",
    "PostureGradients",
    "existence_gradient",
    "force_gradient",
    "grasp_derivatives",
    "margin_gradient",
    "objective_gradient",
    "payload_gradient",
    "posture_gradients",
]
