"""The analyses of a sweep, run in batches over the samples of a chunk with the native solver.

Each analysis fills its columns of the chunk's table (see :func:`analysis_columns`):
``<analysis>.answer``, ``.margin``, ``.status``, ``.time`` (the solver's time per sample [s])
and a few of its own. A batch that raises is solved again problem by problem, so that one
bad sample is recorded as failed (status ``error``, the message in the row's ``error``) and
the others still get their answers.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.grasp import Grasp
from ..core.problems import (
    Bounds,
    CapacityProblem,
    ExistenceProblem,
    ForceClosureProblem,
    OptimizationProblem,
    describe_bound,
)
from ..core.results import Certificate
from .spec import Analyses


@dataclass(frozen=True, eq=False)
class Assembled:
    """A sample in contact, ready for the solver: its row in the chunk, grasp, bounds, task
    wrench [N, N m] (zeros when the document gives none), gravity [m/s^2], weights."""

    row: int
    grasp: Grasp
    bounds: Bounds
    wrench: np.ndarray
    gravity: np.ndarray
    weights: np.ndarray | None


class Rows:
    """The columns of one chunk, filled row by row; ``float`` columns default to NaN, the
    others to null."""

    def __init__(self, columns: Sequence[tuple[str, str]], n: int) -> None:
        self.types = dict(columns)
        self.names = [name for name, _ in columns]
        self.data: dict[str, list[Any]] = {name: [math.nan if kind == "float" else None] * n for name, kind in columns}
        self.n = n

    def set(self, row: int, name: str, value: Any) -> None:
        """Store a value (numbers and booleans as given, NumPy scalars too: the table's column
        types convert them; strings for ``str`` columns)."""
        if value is not None and self.types[name] == "str" and not isinstance(value, str):
            value = str(value)
        self.data[name][row] = value

    def get(self, row: int, name: str) -> Any:
        return self.data[name][row]

    def fail(self, row: int, message: str) -> None:
        """Mark the row failed (status ``error``), keeping the first messages."""
        self.data["status"][row] = "error"
        old = self.data["error"][row]
        self.data["error"][row] = message if not old else f"{old}; {message}"


def analysis_columns(analyses: Analyses, fingers: Sequence[str], joints: Sequence[str]) -> list[tuple[str, str]]:
    """The analysis columns, in table order, with their kinds (float, int, bool, str)."""
    cols: list[tuple[str, str]] = []

    def common(prefix: str, answer: str) -> None:
        cols.extend(
            [
                (f"{prefix}.answer", answer),
                (f"{prefix}.margin", "float"),
                (f"{prefix}.status", "str"),
                (f"{prefix}.time", "float"),
            ]
        )

    if analyses.force_closure:
        common("force_closure", "bool")
        cols.append(("force_closure.rank", "int"))
    if analyses.optimization:
        common("optimization", "float")
        cols.append(("optimization.iterations", "int"))
        cols.extend((f"optimization.normal.{f}", "float") for f in fingers)
        cols.extend([("optimization.torque_usage", "float"), ("optimization.torque_joint", "str")])
        if analyses.joint_torques:
            cols.extend((f"optimization.tau.{j}", "float") for j in joints)
            cols.extend((f"optimization.usage.{j}", "float") for j in joints)
    for name, _ in analyses.existence:
        common(f"existence.{name}", "bool")
        cols.append((f"existence.{name}.limiting", "str"))
    for name, _ in analyses.capacity:
        common(f"capacity.{name}", "float")
        cols.extend([(f"capacity.{name}.limiting", "str"), (f"capacity.{name}.limiting_bound", "str")])
    if analyses.min_friction:
        common("min_friction", "float")
        cols.append(("min_friction.rounds", "int"))
    if analyses.collisions:
        cols.extend([("collisions.depth", "float"), ("collisions.link", "str"), ("collisions.other", "str")])
    return cols


# ---------------------------------------------------------------------------------------------
# Batches that survive a bad sample


def _solve(
    rows: Rows, items: Sequence[Assembled], what: str, make: Callable[[Assembled], Any], batch: Callable
) -> list[Any]:
    """Build one problem per item and solve them in one batch; on an error, one by one.
    Returns the results, None where a problem could not be built or solved."""
    problems: list[Any] = []
    for it in items:
        try:
            problems.append(make(it))
        except Exception as err:  # noqa: BLE001 - recorded on the sample's row
            rows.fail(it.row, f"{what}: {type(err).__name__}: {err}")
            problems.append(None)
    good = [i for i, p in enumerate(problems) if p is not None]
    out: list[Any] = [None] * len(items)
    if not good:
        return out
    try:
        for i, r in zip(good, batch([problems[i] for i in good])):
            out[i] = r
    except Exception:  # noqa: BLE001 - find the problem at fault
        for i in good:
            try:
                out[i] = batch([problems[i]])[0]
            except Exception as err:  # noqa: BLE001
                rows.fail(items[i].row, f"{what}: {type(err).__name__}: {err}")
    return out


def _set_common(rows: Rows, row: int, prefix: str, answer: Any, margin: float, status: str, time: float) -> None:
    rows.set(row, f"{prefix}.answer", answer)
    rows.set(row, f"{prefix}.margin", margin)
    rows.set(row, f"{prefix}.status", status)
    rows.set(row, f"{prefix}.time", time)


def _error_status(rows: Rows, items: Sequence[Assembled], results: Sequence[Any], prefix: str) -> None:
    for it, r in zip(items, results):
        if r is None:
            rows.set(it.row, f"{prefix}.status", "error")


def cone_margin(grasp: Grasp, x: np.ndarray) -> float:
    """Smallest eigenvalue of ``P(x)``: ``min_j (s_j - |u_j|)`` over the arrow pieces."""
    cones = grasp.cones
    s = cones.C @ x
    u = np.einsum("jam,m->ja", cones.D, x)
    return float(np.min(s - np.sqrt(np.einsum("ja,ja->j", u, u))))


def torque_usage(tau: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Each joint's share of its limit (``JointTorque.usage``): ``tau / upper`` for ``tau >= 0``,
    ``tau / lower`` below; 0 without a limit; ``inf`` past a zero limit."""
    bound = np.where(tau >= 0, upper, lower)
    with np.errstate(divide="ignore", invalid="ignore"):
        usage = np.where(np.isfinite(bound), tau / np.where(bound == 0, 1.0, bound), 0.0)
        usage = np.where(np.isfinite(bound) & (bound == 0), np.where(tau == 0, 0.0, np.inf), usage)
    return usage


def limiting_bounds(
    certificate: Certificate | None, bounds: Bounds, grasp: Grasp, joints: Sequence[str], fingers: Sequence[str]
) -> tuple[str, str]:
    """The bounds that block a wrench (largest certificate multipliers): text, and the first."""
    if certificate is None:
        return "", ""
    top = certificate.active_bounds(bounds, grasp.m, top=3)
    if not top:
        return "friction cones", "friction cones"
    names = [describe_bound(label, joints, grasp, fingers) for label, _ in top]
    return "; ".join(f"{n} ({w:.3g})" for n, (_, w) in zip(names, top)), names[0]


# ---------------------------------------------------------------------------------------------
# The analyses


def run_analyses(
    analyses: Analyses,
    rows: Rows,
    items: Sequence[Assembled],
    fingers: Sequence[str],
    joints: Sequence[str],
    solver: Any,
) -> None:
    """Run every analysis of ``analyses`` on ``items`` in batches, filling ``rows``."""
    if not items:
        return
    if analyses.force_closure:
        _force_closure(rows, items, solver)
    if analyses.optimization:
        _optimization(analyses, rows, items, fingers, joints, solver)
    for name, wrench in analyses.existence:
        _existence(name, wrench, rows, items, fingers, joints, solver)
    for name, cap in analyses.capacity:
        _capacity(name, cap, rows, items, fingers, joints, solver)
    if analyses.min_friction:
        _min_friction(analyses, rows, items, solver)


def _wrench_of(it: Assembled, w: Any) -> np.ndarray:
    if isinstance(w, str):
        return it.wrench if w == "document" else np.zeros(6)
    return np.asarray(w, dtype=float)


def _force_closure(rows: Rows, items: Sequence[Assembled], solver: Any) -> None:
    res = _solve(rows, items, "force_closure", lambda it: ForceClosureProblem(it.grasp), solver.force_closure_batch)
    for it, r in zip(items, res):
        if r is not None:
            _set_common(rows, it.row, "force_closure", r.has_force_closure, r.margin, r.status, r.solve_time)
            rows.set(it.row, "force_closure.rank", r.rank)
    _error_status(rows, items, res, "force_closure")


def _optimization(
    analyses: Analyses, rows: Rows, items: Sequence[Assembled], fingers: Sequence[str], joints: Sequence[str], solver
) -> None:
    def make(it: Assembled) -> OptimizationProblem:
        W = _wrench_of(it, analyses.optimization_wrench)
        return OptimizationProblem(it.grasp, it.bounds, W, it.weights, analyses.objective)  # type: ignore[arg-type]

    res = _solve(rows, items, "optimization", make, solver.optimization_batch)
    for it, r in zip(items, res):
        if r is None:
            continue
        margin = math.nan
        if r.force is not None and np.all(np.isfinite(r.force)):
            x = r.force
            margin = cone_margin(it.grasp, x)
            for f, fn in zip(fingers, it.grasp.normal_forces(x)):
                rows.set(it.row, f"optimization.normal.{f}", fn)
            b = it.bounds
            if b.jacobian is not None:
                tau = b.joint_torques(x)
                assert tau is not None and b.effort_lower is not None and b.effort_upper is not None
                usage = torque_usage(tau, b.effort_lower, b.effort_upper)
                j = int(np.argmax(usage))
                rows.set(it.row, "optimization.torque_usage", usage[j])
                rows.set(it.row, "optimization.torque_joint", joints[j])
                if analyses.joint_torques:
                    for name, t, u in zip(joints, tau, usage):
                        rows.set(it.row, f"optimization.tau.{name}", t)
                        rows.set(it.row, f"optimization.usage.{name}", u)
        _set_common(rows, it.row, "optimization", r.objective, margin, r.status, r.solve_time)
        rows.set(it.row, "optimization.iterations", r.iterations)
    _error_status(rows, items, res, "optimization")


def _existence(name: str, wrench: Any, rows: Rows, items: Sequence[Assembled], fingers, joints, solver) -> None:
    prefix = f"existence.{name}"
    res = _solve(
        rows,
        items,
        prefix,
        lambda it: ExistenceProblem(it.grasp, it.bounds, _wrench_of(it, wrench)),
        solver.existence_batch,
    )
    for it, r in zip(items, res):
        if r is None:
            continue
        _set_common(rows, it.row, prefix, r.feasible, r.margin, r.status, r.solve_time)
        if not r.feasible:
            text = limiting_bounds(r.certificate, it.bounds, it.grasp, joints, fingers)[0]
            rows.set(it.row, f"{prefix}.limiting", text or r.message)
        else:
            rows.set(it.row, f"{prefix}.limiting", "")
    _error_status(rows, items, res, prefix)


def _direction(it: Assembled, direction: Any) -> np.ndarray:
    if isinstance(direction, str):  # payload: the weight of 1 kg at the reference point
        return np.concatenate([-it.gravity, np.zeros(3)])
    return np.asarray(direction, dtype=float)


def _capacity(name: str, cap: Any, rows: Rows, items: Sequence[Assembled], fingers, joints, solver) -> None:
    prefix = f"capacity.{name}"

    def make(it: Assembled) -> CapacityProblem:
        return CapacityProblem(it.grasp, it.bounds, _direction(it, cap.direction), _wrench_of(it, cap.base))

    res = _solve(rows, items, prefix, make, solver.capacity_batch)
    above: list[tuple[Assembled, np.ndarray]] = []
    for it, r in zip(items, res):
        if r is None:
            continue
        _set_common(rows, it.row, prefix, r.capacity, math.nan, r.status, r.solve_time)
        s = r.capacity
        if cap.limiting and np.isfinite(s):
            s_above = s + (cap.factor - 1.0) * max(abs(s), 1e-9)
            above.append((it, _wrench_of(it, cap.base) + s_above * _direction(it, cap.direction)))
    _error_status(rows, items, res, prefix)
    if not above:
        return
    sub = [it for it, _ in above]
    wrenches = {it.row: w for it, w in above}
    ex = _solve(
        rows,
        sub,
        f"{prefix}.limiting",
        lambda it: ExistenceProblem(it.grasp, it.bounds, wrenches[it.row]),
        solver.existence_batch,
    )
    for it, r in zip(sub, ex):
        if r is None:
            continue
        rows.set(it.row, f"{prefix}.margin", r.margin)
        rows.set(it.row, f"{prefix}.time", rows.get(it.row, f"{prefix}.time") + r.solve_time)
        if r.feasible:
            text = first = "(feasible just above the capacity)"
        else:
            text, first = limiting_bounds(r.certificate, it.bounds, it.grasp, joints, fingers)
        rows.set(it.row, f"{prefix}.limiting", text)
        rows.set(it.row, f"{prefix}.limiting_bound", first)


def _min_friction(analyses: Analyses, rows: Rows, items: Sequence[Assembled], solver: Any) -> None:
    """Least common ``mu`` with force closure: closure at ``upper``? at ``lower``? then
    bisection on the sign of the margin until the bracket is narrower than the tolerance."""
    lower, upper, tol = analyses.friction_lower, analyses.friction_upper, analyses.friction_tolerance
    n = len(items)
    lo = np.full(n, lower)
    hi = np.full(n, upper)
    margin_hi = np.full(n, math.nan)
    spent = np.zeros(n)
    rounds = np.zeros(n, dtype=int)
    status = [""] * n
    failed = np.zeros(n, dtype=bool)

    def closure(idx: np.ndarray, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        sub = [items[i] for i in idx]
        mus = {it.row: m for it, m in zip(sub, mu)}
        res = _solve(
            rows,
            sub,
            "min_friction",
            lambda it: ForceClosureProblem(it.grasp.with_friction(mus[it.row])),
            solver.force_closure_batch,
        )
        ok = np.zeros(len(idx), dtype=bool)
        margin = np.full(len(idx), math.nan)
        for k, (i, r) in enumerate(zip(idx, res)):
            rounds[i] += 1
            if r is None:
                failed[i] = True
                continue
            spent[i] += r.solve_time
            ok[k], margin[k] = r.has_force_closure, r.margin
        return ok, margin

    ranks = np.array([it.grasp.rank for it in items])
    active = np.flatnonzero(ranks == 6)
    for i in np.flatnonzero(ranks < 6):
        status[i] = "rank_deficient"
    if active.size:
        ok, m = closure(active, hi[active])
        for i, good, mi in zip(active, ok, m):
            if not good and not failed[i]:
                status[i] = "not_closable"
            margin_hi[i] = mi
        active = np.array([i for i, good in zip(active, ok) if good and not failed[i]], dtype=int)
    if active.size:
        ok, m = closure(active, lo[active])
        for i, good, mi in zip(active, ok, m):
            if good:
                hi[i], margin_hi[i], status[i] = lo[i], mi, "at_lower"
        active = np.array([i for i, good in zip(active, ok) if not good and not failed[i]], dtype=int)
    while active.size:
        mid = 0.5 * (lo[active] + hi[active])
        ok, m = closure(active, mid)
        for i, good, mi, x in zip(active, ok, m, mid):
            if good:
                hi[i], margin_hi[i] = x, mi
            else:
                lo[i] = x
        active = np.array([i for i in active if hi[i] - lo[i] > tol and not failed[i]], dtype=np.int64)
    for j, it in enumerate(items):
        if failed[j]:
            rows.set(it.row, "min_friction.status", "error")
            continue
        st = status[j] or "optimal"
        answer = hi[j] if st in ("optimal", "at_lower") else math.nan
        _set_common(rows, it.row, "min_friction", answer, margin_hi[j], st, spent[j])
        rows.set(it.row, "min_friction.rounds", rounds[j])
