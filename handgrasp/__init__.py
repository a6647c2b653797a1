"""handgrasp: exact grasp analysis of multi-fingered hands with friction cones as LMIs."""

from .core.cones import cone_basis_matrices, cone_margin, lmi_block, lmi_matrix, log_det_block
from .core.contacts import MODEL_DIMS, Contact, canonical_tangent
from .core.exceptions import (
    GraspFileError,
    HandgraspError,
    InvalidInputError,
    SolverError,
    SolverNotAvailableError,
    UnknownSolverError,
)
from .core.grasp import Grasp, compute_grasp_map
from .core.problems import (
    Bounds,
    CapacityProblem,
    ExistenceProblem,
    ForceClosureProblem,
    OptimizationProblem,
)
from .core.results import (
    CapacityResult,
    Certificate,
    ExistenceResult,
    ForceCheck,
    ForceClosureResult,
    OptimizationResult,
    check_force,
)
from .core.solve import check_existence, check_force_closure, optimize_forces, wrench_capacity
from .solvers import get_solver

__version__ = "0.1.0"

#: Hand-level names, imported on first use so that ``import handgrasp`` stays free of Pinocchio.
_LAZY = {
    "Hand": "handgrasp.hand.model",
    "HandPosture": "handgrasp.hand.model",
    "load_hand": "handgrasp.hand.model",
    "Pose": "handgrasp.hand.objects",
    "Sphere": "handgrasp.hand.objects",
    "Box": "handgrasp.hand.objects",
    "Cylinder": "handgrasp.hand.objects",
    "solve_contact_ik": "handgrasp.hand.contact_ik",
    "FingerContact": "handgrasp.hand.hand_grasp",
    "grasp_at_posture": "handgrasp.hand.hand_grasp",
    "joint_torque_report": "handgrasp.hand.hand_grasp",
    "spec_from_hand_document": "handgrasp.files.hand_document",
    "hand_from_document": "handgrasp.files.hand_document",
    "load_grasp_file": "handgrasp.files.grasp_file",
}


def __getattr__(name: str):
    if name in _LAZY:
        from importlib import import_module

        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'handgrasp' has no attribute {name!r}")

__all__ = [*_LAZY,
    "MODEL_DIMS",
    "Bounds",
    "CapacityProblem",
    "CapacityResult",
    "Certificate",
    "Contact",
    "ExistenceProblem",
    "ExistenceResult",
    "ForceCheck",
    "ForceClosureProblem",
    "ForceClosureResult",
    "Grasp",
    "GraspFileError",
    "HandgraspError",
    "InvalidInputError",
    "OptimizationProblem",
    "OptimizationResult",
    "SolverError",
    "SolverNotAvailableError",
    "UnknownSolverError",
    "canonical_tangent",
    "check_existence",
    "check_force",
    "check_force_closure",
    "compute_grasp_map",
    "cone_basis_matrices",
    "cone_margin",
    "get_solver",
    "lmi_block",
    "lmi_matrix",
    "log_det_block",
    "optimize_forces",
    "wrench_capacity",
]
