"""Disturbances a grasp cannot resist: what the friction cones alone say, to be checked in
physics.

Without force closure some object wrenches cannot be balanced by any contact forces within
the cones. Of the twelve signed axis wrenches (forces of ``force`` [N] along the base axes,
moments of ``moment`` [N m] about them, acting on the object about its reference point),
:func:`unresisted_disturbances` returns those for which the fingers would have to apply
``F - d`` (``F`` the task wrench) and force existence with the cones alone (no force or torque
bounds) says no, with a verified certificate.
"""

from __future__ import annotations

import numpy as np

from ..core.problems import Bounds, ExistenceProblem
from ..hand.hand_grasp import HandGrasp
from ..solvers import get_solver


def axis_disturbances(force: float, moment: float) -> np.ndarray:
    """The twelve signed axis wrenches (12, 6): ``+-force`` along x, y, z [N], then
    ``+-moment`` about x, y, z [N m]."""
    out = np.zeros((12, 6))
    for axis in range(6):
        size = force if axis < 3 else moment
        out[2 * axis, axis] = size
        out[2 * axis + 1, axis] = -size
    return out


def unresisted_disturbances(grasp: HandGrasp, force: float, moment: float, solver: str = "native") -> list[np.ndarray]:
    """The axis disturbances (:func:`axis_disturbances`) that no contact forces within the
    grasp's friction cones can resist on top of its task wrench (existence of ``x`` in the
    cones with ``G x = F - d`` infeasible, certificate verified)."""
    backend = get_solver(solver)
    task = np.zeros(6) if grasp.wrench is None else np.asarray(grasp.wrench, dtype=float)
    out = []
    for d in axis_disturbances(force, moment):
        result = backend.existence(ExistenceProblem(grasp.grasp, Bounds(), task - d))
        if not result.feasible and result.verify_certificate():
            out.append(d)
    return out
