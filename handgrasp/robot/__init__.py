"""The robot layer: floating-base robots (legged, humanoid) standing on planes, beside the hand
layer and sharing its contact, frame and Jacobian code. Imports Pinocchio. See ``docs/stances.md``."""

from .answers import StanceAnalysis, analyze_stance, least_friction
from .feet import FootShape, foot_shape
from .model import KNOWN_ROBOTS, Robot, RobotPosture, load_robot
from .stance import FootContact, Stance, Surface, stance_at_posture

__all__ = [
    "KNOWN_ROBOTS",
    "FootContact",
    "FootShape",
    "Robot",
    "RobotPosture",
    "Stance",
    "StanceAnalysis",
    "Surface",
    "analyze_stance",
    "foot_shape",
    "least_friction",
    "load_robot",
    "stance_at_posture",
]
