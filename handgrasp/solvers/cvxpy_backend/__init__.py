"""The ``cvxpy`` backend: the reference solver, on Clarabel by default (SCS, MOSEK if installed).

Two equivalent formulations of the friction cones (docs/concepts.md, "Contact models and their cones"):

- ``form="lmi"``, the paper's form: one PSD constraint per contact block
  ``P_i(x) = sum_j x_ij S_ij`` (``handgrasp.core.cones.cone_basis_matrices``) and ``cp.log_det``
  of each block for the MAXDET barrier;
- ``form="soc"``: every arrow block ``[[s I, u], [u^T, s]]`` of ``handgrasp.core.cones.arrow_pieces``
  as ``cp.SOC(s, u)``, and its log determinant in closed form,
  ``ln det = (q - 1) ln s + ln(s - |u|^2 / s)`` (``ln s`` for a 1 x 1 piece), written in DCP.

A margin ``P(x) >= t I`` is written blockwise in the LMI form and as ``s_j - t >= |u_j|`` in the
SOC form: the smallest eigenvalue of an arrow block is ``s - |u|`` (or ``s`` when ``q = 1``).

Users can add constraints of their own: ``CvxpySolver(constraints=lambda x: [x[2] <= 5])``
appends them (on the stacked contact wrench ``x``, a ``cp.Variable(m)``) to every problem.
"""

from .formulation import (
    PIP_NAMES,
    CvxpyModel,
    certificate_problem,
    check_solver_installed,
    cone_constraints,
    dual_cone_constraints,
    log_det_expression,
    log_det_value,
)
from .parametrized import ParametrizedMaxdet
from .solver import CvxpySolver

__all__ = [
    "PIP_NAMES",
    "CvxpyModel",
    "CvxpySolver",
    "ParametrizedMaxdet",
    "certificate_problem",
    "check_solver_installed",
    "cone_constraints",
    "dual_cone_constraints",
    "log_det_expression",
    "log_det_value",
]
