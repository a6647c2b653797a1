"""handgrasp: exact grasp analysis of multi-fingered hands with friction cones as LMIs.

Three questions about contacts on an object (Han, Trinkle & Li, IEEE T-RA 2000), with the
friction cones kept exact (point contacts ``pcwf``, soft fingers ``sfce`` and ``sfcl``):

1. force closure: can the contacts resist every object wrench?  ``check_force_closure``
2. force existence: can they apply a given wrench within the cones and joint-effort or
   contact-force bounds (a "no" with a dual certificate)?  ``check_existence``
3. force optimization: the best contact forces, ``min w^T x - ln det P(x)``.  ``optimize_forces``

plus the wrench capacity along a direction, e.g. a payload in kg (``wrench_capacity``).

Data flow: hand (``load_hand``, a URDF through Pinocchio) -> contacts (``Sphere``/``Box``/
``Cylinder``, ``solve_contact_ik``, or plain ``Contact`` objects) -> grasp (``Grasp``: G;
``grasp_at_posture``: also J, g(q), the task wrench) -> problem (``ForceClosureProblem``,
``ExistenceProblem``, ``OptimizationProblem``, ``CapacityProblem``, with ``Bounds``) -> solver
(``get_solver("native" | "cvxpy" | "linearized")``) -> result (frozen; ``result.check()``
rechecks it, ``verify_certificate()`` checks a "no").

Units are SI; contact wrenches ``x = (x1, x2, x3[, x4])`` are in each contact's frame
``[t1 t2 n]`` with ``n`` the inward normal. Files: ``load_grasp_file`` (plain grasps and hand
grasp documents, stance documents); robots standing on planes: ``Robot``,
``stance_at_posture``, ``analyze_stance``; command line: ``handgrasp analyze | demo | view |
sweep | plot | bench | improve | simulate`` (``simulate_grasp``: the grasp in MuJoCo under the
torques of its forces). Documentation: the ``docs/`` folder of the repository (concepts.md,
python_api.md, grasp_files.md, hand_documents.md, stances.md, json_output.md, gradients.md,
solvers.md, sweeps.md, bench.md, simulation.md).
"""

from .core.cones import cone_basis_matrices, cone_margin, lmi_block, lmi_matrix, log_det_block
from .core.contacts import MODEL_DIMS, Contact, canonical_tangent
from .core.exceptions import (
    GraspFileError,
    HandgraspError,
    InvalidInputError,
    SimulationError,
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
from .core.loop import GraspLoop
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
    "load_hand_grasp": "handgrasp.files.hand_document",
    "posture_gradients": "handgrasp.gradients.answers",
    "margin_gradient": "handgrasp.gradients.answers",
    "improve_grasp": "handgrasp.gradients.improve",
    "hand_grasp_from_document": "handgrasp.files.hand_document",
    "SceneOptions": "handgrasp.sim.scene",
    "simulate_grasp": "handgrasp.sim.simulate",
    "SimulationResult": "handgrasp.sim.result",
    "Robot": "handgrasp.robot.model",
    "RobotPosture": "handgrasp.robot.model",
    "load_robot": "handgrasp.robot.model",
    "Surface": "handgrasp.robot.stance",
    "FootContact": "handgrasp.robot.stance",
    "Stance": "handgrasp.robot.stance",
    "stance_at_posture": "handgrasp.robot.stance",
    "analyze_stance": "handgrasp.robot.answers",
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
    "GraspLoop",
    "HandgraspError",
    "InvalidInputError",
    "OptimizationProblem",
    "OptimizationResult",
    "SimulationError",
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
