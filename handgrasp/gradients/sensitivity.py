"""Sensitivity of the grasp programs' answers to their data: ``G``, the bound rows ``A x <= b``.

Each answer is the optimal value of a convex program whose data move with a parameter
``theta`` (here the posture); the cones, in contact frames, do not move. At an optimum the
active constraints are equalities of a smooth system, whose KKT conditions are solved here by
Newton's method (from the backend's answer, to machine precision), giving the multipliers
``mu``. Then (the envelope theorem) the value's derivative is the Lagrangian's,
``dV/dtheta = -mu . dc/dtheta`` (``L = f - mu . c``), and the optimal point's comes from the
linearized KKT system (implicit differentiation).

Where the answer is not differentiable, a reason is given instead of a number: a constraint
that is only weakly active (the active set changes here), a singular KKT system (multipliers or
optimal point not unique), a contact force on its cone's axis or at its apex with a multiplier on
the dual cone's boundary, a margin capped at 1.

The programs (docs/gradients.md):

- margins (force closure, existence): ``max t`` s.t. ``G x = F`` (closure: ``F = 0`` and the
  normal components summing to 1), every arrow piece ``c.x - |D x| >= t``, every bound row
  ``b - A x >= t`` and (existence) ``t <= 1``;
- capacity: ``max s`` s.t. ``G x = F0 + s d``, the closed cones, ``A x <= b``;
- MAXDET: ``min w.x - ln det P(x)`` s.t. ``G x = F``, ``A x <= b``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.cones import dual_cone_margin
from ..core.grasp import Grasp

#: Slack (relative to the problem's force scale) below which a constraint counts as active at
#: the backend's answer.
ACTIVE_RTOL = 1e-6
#: A multiplier below this (relative to the largest) or an inactive slack below this (relative
#: to the scale) at the polished optimum: the active set may change here.
DEGENERATE_RTOL = 1e-9
#: KKT residual (relative) at which Newton's polish stops.
POLISH_RTOL = 1e-13
#: Condition number (after equilibration) above which the KKT matrix counts as singular.
SINGULAR_COND = 1e12
SINGULAR_REASON = "the optimality system is singular: the multipliers or the optimal point are not unique"
#: Largest difference (relative) between the polished value and the backend's.
AGREEMENT_RTOL = 1e-6


@dataclass(frozen=True, eq=False)
class DataDerivatives:
    """Derivatives of a program's data along ``n`` parameters: grasp_map ``dG/dtheta (n, 6, m)``;
    rows ``dA/dtheta (n, r, m)`` and rhs ``db/dtheta (n, r)`` of the bound rows ``A x <= b``
    (``Bounds.inequalities`` order)."""

    grasp_map: np.ndarray
    rows: np.ndarray
    rhs: np.ndarray


@dataclass(frozen=True, eq=False)
class Sensitivity:
    """An optimal value and its derivatives.

    value: the polished optimal value; gradient: ``(n,)`` its derivative per parameter, or None;
    force: the polished optimal contact wrench ``x`` (or None); force_gradient: ``(n, m)``
    ``dx*/dtheta`` (None when ``x*`` is not differentiable, also when the value is);
    reason: why the value is not differentiable ('' when it is); force_reason: the same for ``x*``;
    estimate: where the value has no derivative because the optimality system is singular or
    could not be solved, the Lagrangian's derivative at the backend's point with least-squares
    multipliers (one candidate among the one-sided derivatives: a direction to try, not a
    derivative), else None.
    """

    value: float
    gradient: np.ndarray | None
    force: np.ndarray | None
    force_gradient: np.ndarray | None
    reason: str = ""
    force_reason: str = ""
    estimate: np.ndarray | None = None


def _fail(value: float, reason: str, estimate: np.ndarray | None = None) -> Sensitivity:
    return Sensitivity(value, None, None, None, reason, reason, estimate)


def _estimate(prog: _Program, act: _Active, v: np.ndarray) -> np.ndarray | None:
    """``-mu . dc/dtheta`` (sign of the answer) with the least-squares multipliers of the
    stationarity ``grad f = Jc^T mu`` at ``v``; None when they do not satisfy it."""
    c, Jc, dc, _, _ = _constraints(prog, act, v)
    _, grad, _ = _objective(prog, v)
    mu = np.linalg.lstsq(Jc.T, grad, rcond=None)[0]
    if np.abs(Jc.T @ mu - grad).max(initial=0.0) > 1e-6 * max(1.0, float(np.abs(grad).max())):
        return None
    dV = -(dc @ mu)
    return -dV if prog.maximize else dV


@dataclass
class _Program:
    """One program in the variables ``v`` (``x``, then ``t`` or ``s`` for a maximization)."""

    grasp: Grasp
    E: np.ndarray  # linear equality rows  E v = e
    e: np.ndarray
    Ed: np.ndarray  # (n, ne, nv): dE/dtheta
    L: np.ndarray  # linear inequality rows  L v <= l
    l: np.ndarray  # noqa: E741
    Ld: np.ndarray  # (n, nl, nv): dL/dtheta
    ld: np.ndarray  # (n, nl): dl/dtheta
    beta: float  # margin programs: the cone pieces read c.x - |D x| - beta t >= 0
    maximize: bool  # max v[-1] (margins, capacity), else MAXDET: min w.x - ln det P(x) (x only)
    weights: np.ndarray | None = None  # MAXDET's w

    @property
    def m(self) -> int:
        return self.grasp.m


def _pieces(prog: _Program):
    cones = prog.grasp.cones
    return cones.C, cones.D, cones.q


def _objective(prog: _Program, v: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """``f``, ``grad f``, ``hess f`` (a minimization: ``-t`` for the maximizations)."""
    nv = v.shape[0]
    if prog.maximize:
        g = np.zeros(nv)
        g[-1] = -1.0
        return -float(v[-1]), g, np.zeros((nv, nv))
    C, D, q = _pieces(prog)
    x = v
    s = C @ x
    u = np.einsum("jam,m->ja", D, x)
    phi = s * s - np.einsum("ja,ja->j", u, u)
    if np.any(s <= 0) or np.any(phi <= 0):
        return np.inf, np.zeros(nv), np.zeros((nv, nv))
    assert prog.weights is not None
    f = float(prog.weights @ x - np.sum((q - 2) * np.log(s) + np.log(phi)))
    dphi = 2 * s[:, None] * C - 2 * np.einsum("ja,jam->jm", u, D)
    grad = prog.weights - ((q - 2) / s) @ C - (1 / phi) @ dphi
    H = np.einsum("j,jm,jn->mn", (q - 2) / s**2, C, C)
    H += np.einsum("j,jm,jn->mn", 1 / phi**2, dphi, dphi)
    H -= np.einsum("j,jmn->mn", 2 / phi, np.einsum("jm,jn->jmn", C, C) - np.einsum("jam,jan->jmn", D, D))
    return f, grad, H


@dataclass
class _Active:
    lin: np.ndarray  # indices of active linear inequality rows
    cones: np.ndarray  # indices of active cone pieces with u != 0 (margin and capacity programs)
    apex: np.ndarray  # contacts held at x_i = 0 (capacity)
    tips: np.ndarray = field(default_factory=lambda: np.array([], dtype=int))  # active pieces with u = 0

    def tip_groups(self, D: np.ndarray, owner: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """The tip pieces by contact: ``(pieces, U)`` with ``U`` the distinct non-zero rows of
        their ``D_j`` (the two arrow pieces of a linear soft finger share ``u = (x1, x2)``)."""
        groups = []
        for i in dict.fromkeys(int(owner[j]) for j in self.tips):
            pieces = np.array([j for j in self.tips if owner[j] == i], dtype=int)
            rows: list[np.ndarray] = []
            for j in pieces:
                for row in D[j]:
                    if np.any(row) and not any(np.array_equal(row, r) for r in rows):
                        rows.append(row)
            groups.append((pieces, np.array(rows).reshape(len(rows), D.shape[2])))
        return groups


def _constraints(prog: _Program, act: _Active, v: np.ndarray):
    """The active constraints ``c(v) = 0`` (as ``c >= 0`` for the inequalities), their Jacobian
    and the curvature ``sum mu_j hess c_j`` maker, and ``dc/dtheta`` ``(n, nc)``."""
    nv = v.shape[0]
    m = prog.m
    x = v[:m]
    rows, vals, dcs = [], [], []
    # linear equalities: c = E v - e
    rows.append(prog.E)
    vals.append(prog.E @ v - prog.e)
    dcs.append(np.einsum("nkv,v->nk", prog.Ed, v))
    # active linear inequalities: c = l - L v >= 0
    Li = prog.L[act.lin]
    rows.append(-Li)
    vals.append(prog.l[act.lin] - Li @ v)
    dcs.append(prog.ld[:, act.lin] - np.einsum("nkv,v->nk", prog.Ld[:, act.lin], v))
    # active cone pieces: c = c_j.x - beta t - |D_j x|
    C, D, q = _pieces(prog)
    units = []
    for j in act.cones:
        u = D[j] @ x
        norm = float(np.linalg.norm(u))
        row = np.zeros(nv)
        row[:m] = C[j]
        if q[j] > 1:
            uhat = u / norm if norm > 0 else np.zeros(3)
            row[:m] -= D[j].T @ uhat
            units.append((j, u, norm))
        if prog.beta:
            row[-1] = -prog.beta
        rows.append(row[None, :])
        vals.append(np.array([C[j] @ x - norm - (prog.beta * v[-1] if prog.beta else 0.0)]))
        dcs.append(np.zeros((prog.Ed.shape[0], 1)))
    # active pieces at their tip (u = 0): c = (c_j.x - beta t, D_j x), a cone of multipliers
    n_par = prog.Ed.shape[0]
    for pieces, U in act.tip_groups(D, prog.grasp.cones.contact):
        block = np.zeros((pieces.size + U.shape[0], nv))
        block[: pieces.size, :m] = C[pieces]
        if prog.beta:
            block[: pieces.size, -1] = -prog.beta
        block[pieces.size :, :m] = U
        rows.append(block)
        vals.append(block @ v)
        dcs.append(np.zeros((n_par, block.shape[0])))
    # contacts at their apex: c = x_i
    offsets = prog.grasp.offsets
    for i in act.apex:
        block = np.zeros((offsets[i + 1] - offsets[i], nv))
        block[:, offsets[i] : offsets[i + 1]] = np.eye(offsets[i + 1] - offsets[i])
        rows.append(block)
        vals.append(block @ v)
        dcs.append(np.zeros((prog.Ed.shape[0], block.shape[0])))
    Jc = np.vstack(rows)
    c = np.concatenate(vals)
    dc = np.concatenate(dcs, axis=1)
    n_eq, n_lin = prog.E.shape[0], len(act.lin)

    def curvature(mu: np.ndarray) -> np.ndarray:
        """``sum_j mu_j hess c_j`` of the cone pieces (the linear rows have none)."""
        H = np.zeros((nv, nv))
        for a, (j, u, norm) in enumerate(units):
            if norm <= 0:
                continue
            uhat = u / norm
            Dj = D[j]
            # hess of -|D x| = -D^T (I - uhat uhat^T) D / |u|
            H[:m, :m] += mu[n_eq + n_lin + a] * (-(Dj.T @ (np.eye(3) - np.outer(uhat, uhat)) @ Dj) / norm)
        return H

    return c, Jc, dc, curvature, units


def _polish(prog: _Program, act: _Active, v: np.ndarray):
    """Newton on the KKT system ``grad f - Jc^T mu = 0``, ``c = 0``: ``(v, mu, K, ok)``."""
    c, Jc, dc, curv, _ = _constraints(prog, act, v)
    _, grad, _ = _objective(prog, v)
    mu = np.linalg.lstsq(Jc.T, grad, rcond=None)[0]
    scale = max(1.0, float(np.abs(v).max()))
    ok = False
    K = None
    for _ in range(30):
        c, Jc, dc, curv, _ = _constraints(prog, act, v)
        f, grad, Hf = _objective(prog, v)
        if not np.isfinite(f):
            return v, mu, None, False
        H = Hf - curv(mu)
        r1 = grad - Jc.T @ mu
        r2 = -c
        nv, nc = v.shape[0], c.shape[0]
        K = np.block([[H, -Jc.T], [-Jc, np.zeros((nc, nc))]])
        res = max(
            float(np.abs(r1).max(initial=0.0)) / max(1.0, float(np.abs(grad).max())),
            float(np.abs(r2).max(initial=0.0)) / scale,
        )
        if res <= POLISH_RTOL:
            ok = True
            break
        try:
            step = np.linalg.solve(K, -np.concatenate([r1, r2]))
        except np.linalg.LinAlgError:
            return v, mu, K, False
        dv, dmu = step[:nv], step[nv:]
        alpha = 1.0
        if not prog.maximize:  # MAXDET: stay inside the cones
            for _ in range(50):
                if np.isfinite(_objective(prog, v + alpha * dv)[0]):
                    break
                alpha *= 0.5
        v = v + alpha * dv
        mu = mu + alpha * dmu
    if K is not None and not ok:
        c, Jc, dc, curv, _ = _constraints(prog, act, v)
        f, grad, _ = _objective(prog, v)
        res = max(
            float(np.abs(grad - Jc.T @ mu).max(initial=0.0)) / max(1.0, float(np.abs(grad).max())),
            float(np.abs(c).max(initial=0.0)) / scale,
        )
        ok = res <= 1e3 * POLISH_RTOL
    return v, mu, K, ok


def _equilibrated_condition(K: np.ndarray, sweeps: int = 10) -> float:
    """The condition number of ``S K S`` with ``S`` the diagonal that brings every row's largest
    entry to about 1 (Ruiz's equilibration): the units of the rows (forces, torsions, ``1/|u|``
    curvatures) do not make a regular system look singular."""
    scale = np.ones(K.shape[0])
    for _ in range(sweeps):
        big = np.abs(scale[:, None] * K * scale[None, :]).max(axis=1)
        scale = scale / np.sqrt(np.where(big > 0, big, 1.0))
    return float(np.linalg.cond(scale[:, None] * K * scale[None, :]))


def _slacks(prog: _Program, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Slack of every linear inequality row and of every cone piece (``beta t`` included)."""
    m = prog.m
    x = v[:m]
    lin = prog.l - prog.L @ v
    C, D, q = _pieces(prog)
    cone = C @ x - np.linalg.norm(np.einsum("jam,m->ja", D, x), axis=1)
    if prog.beta:
        cone = cone - prog.beta * v[-1]
    return lin, cone


def _sensitivity(prog: _Program, v0: np.ndarray, value0: float, scale: float) -> Sensitivity:
    """Active set from the backend's point ``v0``, polish, checks, derivatives."""
    n_par = prog.Ed.shape[0]
    m = prog.m
    lin, cone = _slacks(prog, v0)
    tol = ACTIVE_RTOL * scale
    apex = np.array([], dtype=int)
    if not prog.maximize:
        act = _Active(np.flatnonzero(lin <= tol), np.array([], dtype=int), apex)
    else:
        if prog.beta == 0.0:  # capacity: contacts with (almost) no force sit at the apex
            norms = np.array([np.abs(xi).max() for xi in prog.grasp.split(v0[:m])])
            apex = np.flatnonzero(norms <= tol)
        owner = prog.grasp.cones.contact
        C, D, q = _pieces(prog)
        unorm = np.linalg.norm(np.einsum("jam,m->ja", D, v0[:m]), axis=1)
        active = [j for j in np.flatnonzero(cone <= tol) if owner[j] not in set(apex)]
        smooth = np.array([j for j in active if q[j] == 1 or unorm[j] > tol], dtype=int)
        tips = np.array([j for j in active if q[j] > 1 and unorm[j] <= tol], dtype=int)
        act = _Active(np.flatnonzero(lin <= tol), smooth, apex, tips)
    v, mu, K = v0, None, None
    for _ in range(6):
        v, mu, K, ok = _polish(prog, act, v0)
        if not ok or K is None:
            estimate = _estimate(prog, act, v0)
            if K is not None and not _equilibrated_condition(K) <= SINGULAR_COND:
                return _fail(value0, SINGULAR_REASON, estimate)
            return _fail(value0, "the optimality conditions could not be solved at the active constraints", estimate)
        n_eq = prog.E.shape[0]
        nl, nc = len(act.lin), len(act.cones)
        mu_lin, mu_cone = mu[n_eq : n_eq + nl], mu[n_eq + nl : n_eq + nl + nc]
        lin, cone = _slacks(prog, v)
        wrong_lin, wrong_cones = act.lin[mu_lin < 0], act.cones[mu_cone < 0]
        inactive_lin = np.setdiff1d(np.arange(lin.size), act.lin)
        inactive_cone = np.setdiff1d(np.arange(cone.size), np.union1d(act.cones, act.tips))
        if prog.maximize:
            owner = prog.grasp.cones.contact
            inactive_cone = np.array([j for j in inactive_cone if owner[j] not in set(act.apex)], dtype=int)
        violated_lin = inactive_lin[lin[inactive_lin] < -tol] if inactive_lin.size else inactive_lin
        violated_cone = (
            inactive_cone[cone[inactive_cone] < -tol] if (prog.maximize and inactive_cone.size) else np.array([], int)
        )
        if not (wrong_lin.size or wrong_cones.size or violated_lin.size or violated_cone.size):
            break
        # drop the constraints whose multipliers have the wrong sign, add the violated ones
        act = _Active(
            np.union1d(np.setdiff1d(act.lin, wrong_lin), violated_lin).astype(int),
            np.union1d(np.setdiff1d(act.cones, wrong_cones), violated_cone).astype(int),
            act.apex,
            act.tips,
        )
    else:
        return _fail(value0, "no consistent set of active constraints was found")
    assert mu is not None and K is not None
    value = float(v[-1]) if prog.maximize else float(_objective(prog, v)[0])
    if abs(value - value0) > AGREEMENT_RTOL * max(1.0, abs(value0)):
        return _fail(value0, f"the polished optimum ({value:.12g}) differs from the backend's ({value0:.12g})")
    cond = _equilibrated_condition(K)
    if not np.isfinite(cond) or cond > SINGULAR_COND:
        return _fail(value, SINGULAR_REASON, _estimate(prog, act, v))
    c, Jc, dc, curv, units = _constraints(prog, act, v)
    n_eq, nl, nc = prog.E.shape[0], len(act.lin), len(act.cones)
    for _, _, norm in units:
        if norm <= DEGENERATE_RTOL * scale:
            return _fail(value, "a contact force lies on its cone's axis at an active cone: not differentiable")
    ineq_mu = mu[n_eq : n_eq + nl + nc]
    big = max(1e-300, float(np.abs(mu).max(initial=0.0)))
    reason = ""
    if ineq_mu.size and ineq_mu.min() < DEGENERATE_RTOL * big:
        reason = "a constraint is only weakly active: the active set changes here"
    at = n_eq + nl + nc
    C, D, q = _pieces(prog)
    for pieces, U in act.tip_groups(D, prog.grasp.cones.contact):
        if mu[at : at + pieces.size].min() < -DEGENERATE_RTOL * big:
            return _fail(value, "a force on its cone's axis has multipliers outside the dual cone")
        lam0 = float(mu[at : at + pieces.size].sum())
        lamu = float(np.linalg.norm(mu[at + pieces.size : at + pieces.size + U.shape[0]]))
        if lam0 - lamu <= DEGENERATE_RTOL * big:
            if lam0 < lamu - DEGENERATE_RTOL * big:
                return _fail(value, "a force on its cone's axis has multipliers outside the dual cone")
            reason = reason or "a force on its cone's axis has multipliers on the dual cone's boundary"
        at += pieces.size + U.shape[0]
    for i in act.apex:
        d = prog.grasp.contacts[i].dim
        if dual_cone_margin(prog.grasp.contacts[i], mu[at : at + d]) <= DEGENERATE_RTOL * big:
            reason = reason or "a contact without force has a multiplier on its dual cone's boundary"
        at += d
    lin, cone = _slacks(prog, v)
    rest_lin = np.setdiff1d(np.arange(lin.size), act.lin)
    if rest_lin.size and lin[rest_lin].min() <= DEGENERATE_RTOL * scale:
        reason = reason or "an inactive bound is at its limit: the active set changes here"
    if prog.maximize:
        held = set(act.cones) | set(act.tips)
        owner = prog.grasp.cones.contact
        rest = [j for j in range(cone.size) if j not in held and owner[j] not in set(act.apex)]
        if rest and cone[rest].min() <= DEGENERATE_RTOL * scale:
            reason = reason or "an inactive cone is at its bound: the active set changes here"
    # the value's derivative: dV/dtheta = -mu . dc/dtheta (minimization form)
    dV = -(dc @ mu)
    grad = -dV if prog.maximize else dV
    # the optimal point's: K [dv; dmu] = -[d(grad_v L)/dtheta; -dc/dtheta]
    nv = v.shape[0]
    rhs1 = np.zeros((n_par, nv))
    mu_eq = mu[:n_eq]
    rhs1 -= np.einsum("nkv,k->nv", prog.Ed, mu_eq)
    rhs1 += np.einsum("nkv,k->nv", prog.Ld[:, act.lin], mu[n_eq : n_eq + nl])
    rhs = np.concatenate([rhs1, -dc], axis=1)
    sol = np.linalg.solve(K, -rhs.T).T
    dx = sol[:, :m]
    x = v[:m].copy()
    if reason:
        return Sensitivity(value, grad, x, None, "", reason)
    return Sensitivity(value, grad, x, dx, "", "")


# ---------------------------------------------------------------------------------------------
# The programs


def _bound_rows(A: np.ndarray, b: np.ndarray, d: DataDerivatives, t_column: float):
    n = d.grasp_map.shape[0]
    L = np.hstack([A, np.full((A.shape[0], 1), t_column)])
    dL = np.concatenate([d.rows, np.zeros((n, A.shape[0], 1))], axis=2)
    return L, b.copy(), dL, d.rhs.copy()


def closure_sensitivity(grasp: Grasp, x: np.ndarray, margin: float, d: DataDerivatives) -> Sensitivity:
    """The force-closure margin ``t*`` (``max t``: ``G x = 0``, normals summing to 1, pieces
    ``>= t``) at the backend's internal force ``x`` and margin."""
    n, m = d.grasp_map.shape[0], grasp.m
    E = np.zeros((7, m + 1))
    E[:6, :m] = grasp.G
    E[6, grasp.normal_index] = 1.0
    e = np.zeros(7)
    e[6] = 1.0
    dE = np.zeros((n, 7, m + 1))
    dE[:, :6, :m] = d.grasp_map
    prog = _Program(
        grasp, E, e, dE, np.zeros((0, m + 1)), np.zeros(0), np.zeros((n, 0, m + 1)), np.zeros((n, 0)), 1.0, True
    )
    v0 = np.append(np.asarray(x, dtype=float), margin)
    return _sensitivity(prog, v0, margin, max(float(np.abs(x).max()), abs(margin), 1e-300))


def existence_sensitivity(
    grasp: Grasp, wrench: np.ndarray, A: np.ndarray, b: np.ndarray, x: np.ndarray, margin: float, d: DataDerivatives
) -> Sensitivity:
    """The existence margin ``t*`` (``max t``: ``G x = F``, pieces and bound slacks ``>= t``,
    ``t <= 1``) at the backend's force ``x`` and margin."""
    n, m = d.grasp_map.shape[0], grasp.m
    E = np.hstack([grasp.G, np.zeros((6, 1))])
    dE = np.concatenate([d.grasp_map, np.zeros((n, 6, 1))], axis=2)
    L, l, dL, dl = _bound_rows(A, b, d, 1.0)
    cap = np.zeros((1, m + 1))
    cap[0, -1] = 1.0
    L = np.vstack([L, cap])
    l = np.append(l, 1.0)  # noqa: E741
    dL = np.concatenate([dL, np.zeros((n, 1, m + 1))], axis=1)
    dl = np.concatenate([dl, np.zeros((n, 1))], axis=1)
    scale = max(float(np.abs(x).max()), abs(margin), 1e-300)
    if margin >= 1.0 - ACTIVE_RTOL * scale:
        return _fail(margin, "the margin is capped at 1: it does not change with small motions")
    prog = _Program(grasp, E, np.asarray(wrench, dtype=float), dE, L, l, dL, dl, 1.0, True)
    return _sensitivity(prog, np.append(np.asarray(x, dtype=float), margin), margin, scale)


def capacity_sensitivity(
    grasp: Grasp,
    direction: np.ndarray,
    base: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    x: np.ndarray,
    capacity: float,
    d: DataDerivatives,
) -> Sensitivity:
    """The wrench capacity ``s*`` (``max s``: ``G x = F0 + s d``, the closed cones, ``A x <= b``)
    at the backend's force ``x`` and capacity."""
    n = d.grasp_map.shape[0]
    E = np.hstack([grasp.G, -np.asarray(direction, dtype=float)[:, None]])
    dE = np.concatenate([d.grasp_map, np.zeros((n, 6, 1))], axis=2)
    L, l, dL, dl = _bound_rows(A, b, d, 0.0)
    prog = _Program(grasp, E, np.asarray(base, dtype=float), dE, L, l, dL, dl, 0.0, True)
    scale = max(float(np.abs(x).max()), 1e-300)
    return _sensitivity(prog, np.append(np.asarray(x, dtype=float), capacity), capacity, scale)


def maxdet_sensitivity(
    grasp: Grasp,
    wrench: np.ndarray,
    weights: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    x: np.ndarray,
    objective: float,
    d: DataDerivatives,
) -> Sensitivity:
    """The MAXDET optimum ``min w.x - ln det P(x)`` s.t. ``G x = F``, ``A x <= b`` and its
    optimal forces, at the backend's ``x`` and objective."""
    prog = _Program(
        grasp,
        grasp.G,
        np.asarray(wrench, dtype=float),
        d.grasp_map,
        A,
        b,
        d.rows,
        d.rhs,
        0.0,
        False,
        weights=np.asarray(weights, dtype=float),
    )
    scale = max(float(np.abs(x).max()), 1e-300)
    return _sensitivity(prog, np.asarray(x, dtype=float), objective, scale)
