"""The hand layer: a Pinocchio hand model at a posture, the objects it holds, the contact IK and
the grasp at a posture (``G``, ``J``, ``g``). Imports Pinocchio. See ``docs/hand_documents.md``."""

from .contact_ik import solve_contact_ik
from .hand_grasp import FingerContact, HandGrasp, grasp_at_posture, joint_torque_report
from .model import Hand, HandPosture, load_hand
from .objects import Box, Cylinder, GraspObject, Pose, Sphere

__all__ = [
    "Box",
    "Cylinder",
    "FingerContact",
    "GraspObject",
    "Hand",
    "HandGrasp",
    "HandPosture",
    "Pose",
    "Sphere",
    "grasp_at_posture",
    "joint_torque_report",
    "load_hand",
    "solve_contact_ik",
]
