"""The cvxpy formulation of the grasp problems: cones, barriers, certificates, solver options
(shared by ``solver.py`` and ``parametrized.py``)."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import cvxpy as cp
import cvxpy.settings as cps
import numpy as np

from ...core.cones import arrow_pieces, cone_basis_matrices, log_det_block
from ...core.exceptions import InvalidInputError, SolverNotAvailableError
from ...core.grasp import Grasp
from ...core.problems import (
    ExistenceProblem,
)
from ...core.results import (
    INACCURATE,
    INFEASIBLE,
    MAX_ITERATIONS,
    OPTIMAL,
    SOLVER_ERROR,
    UNBOUNDED,
    Certificate,
)

FORMS = ("lmi", "soc")

#: cvxpy solver name -> the pip package that provides it.
PIP_NAMES: dict[str, str] = {
    "CLARABEL": "clarabel",
    "SCS": "scs",
    "MOSEK": "mosek",
    "ECOS": "ecos",
    "ECOS_BB": "ecos",
    "CVXOPT": "cvxopt",
    "SDPA": "sdpa-python",
    "COPT": "coptpy",
    "GUROBI": "gurobipy",
    "XPRESS": "xpress",
    "CPLEX": "cplex",
    "SCIP": "pyscipopt",
    "PIQP": "piqp",
    "QOCO": "qoco",
    "CUCLARABEL": "cuclarabel",
}

#: cvxpy status -> handgrasp status word (``results.py``).
STATUS: dict[str, str] = {
    cp.OPTIMAL: OPTIMAL,
    cp.OPTIMAL_INACCURATE: INACCURATE,
    cp.INFEASIBLE: INFEASIBLE,
    cp.INFEASIBLE_INACCURATE: INACCURATE,
    cp.UNBOUNDED: UNBOUNDED,
    cp.UNBOUNDED_INACCURATE: INACCURATE,
    cps.INFEASIBLE_OR_UNBOUNDED: SOLVER_ERROR,
    cp.USER_LIMIT: MAX_ITERATIONS,
    cp.SOLVER_ERROR: SOLVER_ERROR,
}

#: Tolerances for the last try at a certificate that verifies.
TIGHT_TOL: dict[str, float] = {"CLARABEL": 1e-11, "SCS": 1e-10, "ECOS": 1e-10, "MOSEK": 1e-11}


Constraints = Callable[[cp.Variable], Sequence[cp.Constraint]]


def tolerance_options(solver: str, tol: float | None) -> dict[str, Any]:
    if tol is None:
        return {}
    tol = float(tol)
    if not np.isfinite(tol) or tol <= 0.0:
        raise InvalidInputError("tol", tol, "must be a finite number > 0")
    if solver in ("CLARABEL", "CUCLARABEL"):
        return {"tol_gap_abs": tol, "tol_gap_rel": tol, "tol_feas": tol}
    if solver == "SCS":
        return {"eps_abs": tol, "eps_rel": tol}
    if solver in ("ECOS", "ECOS_BB"):
        return {"abstol": tol, "reltol": tol, "feastol": tol}
    if solver == "MOSEK":
        return {
            "mosek_params": {
                "MSK_DPAR_INTPNT_CO_TOL_PFEAS": tol,
                "MSK_DPAR_INTPNT_CO_TOL_DFEAS": tol,
                "MSK_DPAR_INTPNT_CO_TOL_REL_GAP": tol,
            }
        }
    raise InvalidInputError("tol", tol, f"no tolerance mapping for solver {solver}; pass solver_options instead")


def check_solver_installed(solver: str) -> str:
    """The upper-case cvxpy name of ``solver``; raise if cvxpy cannot find it."""
    if not isinstance(solver, str):
        raise InvalidInputError("solver", solver, "must be a cvxpy solver name, e.g. 'CLARABEL'")
    name = solver.upper()
    installed = cp.installed_solvers()
    if name not in installed:
        package = PIP_NAMES.get(name, name.lower())
        raise SolverNotAvailableError(
            f"cvxpy solver {name!r} is not installed: pip install {package} (installed: {', '.join(installed)})"
        )
    return name


# ---------------------------------------------------------------------------------------------
# Building blocks: cones, margins and barriers on the stacked contact wrench x.


def cone_constraints(
    grasp: Grasp, x: cp.Expression, form: str = "lmi", t: cp.Expression | None = None
) -> list[cp.Constraint]:
    """``P(x) >= t I`` (``P(x) >= 0`` when ``t`` is None), blockwise, in the chosen form."""
    out: list[cp.Constraint] = []
    for contact, start in zip(grasp.contacts, grasp.offsets[:-1], strict=True):
        xi = x[int(start) : int(start) + contact.dim]
        if form == "lmi":
            S = cone_basis_matrices(contact)
            q = S.shape[1]
            block = lmi_expression(S, xi)
            out.append(block >> (0 if t is None else t * np.eye(q)))
            continue
        for piece in arrow_pieces(contact):
            s = piece.c @ xi
            if t is not None:
                s = s - t
            if piece.q == 1:
                out.append(s >= 0)
            else:
                out.append(cp.SOC(s, piece.D @ xi))
    return out


def lmi_expression(S: np.ndarray, xi: cp.Expression) -> cp.Expression:
    """``sum_j xi_j S_j`` as one affine expression (one matrix product, not a sum of terms)."""
    m_i, q, _ = S.shape
    flat = S.reshape(m_i, q * q).T  # (q*q, m_i); S_j symmetric, so the order is immaterial
    return cp.reshape(flat @ xi, (q, q), order="C")


def log_det_expression(grasp: Grasp, x: cp.Expression, form: str = "lmi") -> cp.Expression:
    """``ln det P(x)`` as a concave cvxpy expression (``cp.log_det`` or the closed forms)."""
    terms: list[cp.Expression] = []
    for contact, start in zip(grasp.contacts, grasp.offsets[:-1], strict=True):
        xi = x[int(start) : int(start) + contact.dim]
        if form == "lmi":
            terms.append(cp.log_det(lmi_expression(cone_basis_matrices(contact), xi)))
            continue
        for piece in arrow_pieces(contact):
            s = piece.c @ xi
            if piece.q == 1:
                terms.append(cp.log(s))
                continue
            # ln det = (q - 1) ln s + ln(s - |u|^2/s); the reshape works around cvxpy 1.9.3
            # failing to canonicalize log(s - quad_over_lin(u, s)) (docs/solvers.md).
            inner = s - cp.quad_over_lin(piece.D @ xi, s)
            terms.append((piece.q - 1) * cp.log(s) + cp.log(cp.reshape(inner, (), order="F")))
    return cp.sum(cp.hstack(terms))


def log_det_value(grasp: Grasp, x: np.ndarray) -> float:
    """``ln det P(x)`` from the closed forms (``-inf`` outside the open cones)."""
    pairs = zip(grasp.contacts, grasp.split(x), strict=True)
    return float(sum(log_det_block(c, xi) for c, xi in pairs))


@dataclass
class CvxpyModel:
    """A built cvxpy problem and the handles the backend reads back.

    problem: the ``cp.Problem``; x: the stacked contact wrench ``cp.Variable(m)``;
    scalar: the margin ``t`` or capacity ``s`` variable (None for optimization);
    equilibrium: the constraint ``G x == F``; bounds: the constraint on ``A x <= b`` (or None);
    extra: the user constraints that were appended.
    """

    problem: cp.Problem
    x: cp.Variable
    scalar: cp.Variable | None = None
    equilibrium: cp.Constraint | None = None
    bounds: cp.Constraint | None = None
    extra: list[cp.Constraint] = field(default_factory=list)


@contextmanager
def quiet() -> Iterator[None]:
    """Silence the warnings cvxpy adds to a status handgrasp reports anyway."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
        warnings.filterwarnings("ignore", message="(invalid value|divide by zero) encountered", category=RuntimeWarning)
        yield


def expression_value(expression: Any) -> float:
    """The value of a scalar cvxpy expression after a solve."""
    return float(np.asarray(expression.value, dtype=float))


def normalized_certificate(y: np.ndarray | None, nu: np.ndarray | None) -> Certificate | None:
    if y is None or nu is None:
        return None
    norm = float(np.sqrt(y @ y + nu @ nu))
    if not np.isfinite(norm) or norm == 0.0:
        return None
    return Certificate(y=y / norm + 0.0, nu=nu / norm + 0.0)


def dual_cone_constraints(grasp: Grasp, s: cp.Expression, sigma: cp.Expression | float = 0.0) -> list[cp.Constraint]:
    """``s_i - sigma e3 in K_i*`` for every contact (dual-cone margin ``>= sigma``).

    The dual cones in closed form (``handgrasp.core.cones.dual_cone_margin``): pcwf
    ``mu |s_t| <= s3``; sfce ``|(mu s1, mu s2, mu_t s4)| <= s3``; sfcl ``mu |s_t| <= s3`` and
    ``mu_t |s4| <= s3``.
    """
    out: list[cp.Constraint] = []
    for c, start in zip(grasp.contacts, grasp.offsets[:-1], strict=True):
        si = s[int(start) : int(start) + c.dim]
        top = si[2] - sigma
        if c.model == "pcwf":
            out.append(cp.SOC(top, c.mu * si[:2]))
        elif c.model == "sfce":
            assert c.mu_t is not None
            out.append(cp.SOC(top, cp.hstack([c.mu * si[0], c.mu * si[1], c.mu_t * si[3]])))
        else:
            assert c.mu_t is not None
            out.append(cp.SOC(top, c.mu * si[:2]))
            out.append(cp.abs(c.mu_t * si[3]) <= top)
    return out


def certificate_problem(
    problem: ExistenceProblem,
) -> tuple[cp.Problem, cp.Variable, cp.Variable | None]:
    """The most interior infeasibility certificate:

    ``max sigma`` s.t. ``s = A^T nu - G^T y``, ``s_i - sigma e3 in K_i*``, ``y.F - nu.b = 1``,
    ``nu >= 0``, ``sigma <= 1``. Its optimum is ``> 0`` when some certificate has ``s`` strictly
    inside ``K*`` (always so with a full force box). Returns the problem, ``y`` and ``nu``
    (None without bound rows).
    """
    grasp = problem.grasp
    A, b, _ = problem.inequalities
    y, sigma = cp.Variable(6, name="y"), cp.Variable(name="sigma")
    s = -(grasp.G.T @ y)
    gap = y @ problem.wrench
    constraints: list[cp.Constraint] = [sigma <= 1]
    nu = None
    if A.shape[0]:
        nu = cp.Variable(A.shape[0], name="nu", nonneg=True)
        s = s + A.T @ nu
        gap = gap - nu @ b
    constraints += [gap == 1, *dual_cone_constraints(grasp, s, sigma)]
    return cp.Problem(cp.Maximize(sigma), constraints), y, nu


def join_messages(*parts: str) -> str:
    return "; ".join(p for p in parts if p)
