"""The three questions for one grasp spec, as the JSON object of docs/json_output.md and as a table."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..solvers import Solver, get_solver
from .problems import ExistenceProblem, ForceClosureProblem, OptimizationProblem
from .results import (
    INFEASIBLE,
    OPTIMAL,
    UNBOUNDED,
    ExistenceResult,
    ForceClosureResult,
    OptimizationResult,
)
from .spec import GraspSpec

#: Statuses that answer the question asked (anything else exits non-zero in the CLI).
ANSWERED = {OPTIMAL, INFEASIBLE, UNBOUNDED}


@dataclass(frozen=True, eq=False)
class Analysis:
    """Force closure, and for a given wrench existence and optimization, of one spec."""

    spec: GraspSpec
    solver: str
    force_closure: ForceClosureResult
    existence: ExistenceResult | None
    optimization: OptimizationResult | None

    @property
    def answered(self) -> bool:
        """True when every problem asked for got an answer (not an iteration limit or error)."""
        results = [self.force_closure, self.existence, self.optimization]
        return all(r.status in ANSWERED for r in results if r is not None)

    def to_json(self, matrices: bool = False) -> dict[str, Any]:
        out: dict[str, Any] = {"rank": self.spec.grasp.rank, "force_closure": self.force_closure.to_json()}
        if self.existence is not None:
            out["existence"] = self.existence.to_json()
        if self.optimization is not None:
            out["optimization"] = self.optimization.to_json()
            if self.spec.joint_names is not None and self.optimization.joint_torques is not None:
                out["optimization"]["joint_names"] = list(self.spec.joint_names)
        if self.spec.collisions is not None:
            out["collisions"] = [dict(c) for c in self.spec.collisions]
        if matrices:
            out.update(_matrices(self.spec))
        return out


def _matrices(spec: GraspSpec) -> dict[str, Any]:
    m: dict[str, Any] = {"grasp_map": spec.grasp.G.tolist()}
    bounds = spec.bounds
    if bounds.jacobian is not None:
        m["jacobian"] = bounds.jacobian.tolist()
        m["gravity_torques"] = None if bounds.gravity is None else bounds.gravity.tolist()
    m["contacts"] = [
        {"point": c.position.tolist(), "normal": c.normal.tolist(), "frame": c.frame.tolist(), "model": c.model}
        for c in spec.grasp.contacts
    ]
    m.update(spec.matrices)  # hand grasps add fingers, gaps and more
    return m


def analyze(spec: GraspSpec, solver: str | Solver = "native", **options: Any) -> Analysis:
    """Answer the three questions for ``spec`` with one backend."""
    backend = get_solver(solver, **options)
    closure = backend.force_closure(ForceClosureProblem(spec.grasp))
    existence = optimization = None
    if spec.wrench is not None:
        existence = backend.existence(ExistenceProblem(spec.grasp, spec.bounds, spec.wrench))
        if existence.feasible:
            optimization = backend.optimization(OptimizationProblem(spec.grasp, spec.bounds, spec.wrench, spec.weights))
    return Analysis(spec, backend.name, closure, existence, optimization)


def format_table(analysis: Analysis) -> str:
    """A readable report of an :class:`Analysis`."""
    spec = analysis.spec
    g = spec.grasp
    lines = []
    title = spec.source or "grasp"
    lines.append(f"{title}  (solver: {analysis.solver})")
    if spec.description:
        lines.append(f"  {spec.description}")
    models = ", ".join(g.models)
    lines.append(f"  {g.k} contacts ({models}), m = {g.m}, rank(G) = {g.rank}")
    lines.extend(_collision_lines(spec))
    fc = analysis.force_closure
    lines.append(
        f"  force closure : {'yes' if fc.has_force_closure else 'no ':3}  margin t* = {fc.margin:.6g}"
        f"   [{fc.status}, {fc.iterations} it]" + (f"  ({fc.message})" if fc.message else "")
    )
    if spec.wrench is None:
        lines.append("  no wrench given: existence and optimization skipped")
        return "\n".join(lines)
    lines.append(f"  wrench F      : {_vec(spec.wrench)}")
    ex = analysis.existence
    assert ex is not None
    lines.append(
        f"  existence     : {'yes' if ex.feasible else 'no ':3}  margin t* = {ex.margin:.6g}   [{ex.status}, {ex.iterations} it]"
        + (f"  ({ex.message})" if ex.message else "")
    )
    if ex.certificate is not None and not ex.feasible:
        cert = ex.certificate
        lines.append(
            f"  certificate   : y = {_vec(cert.y)}  (verified: {'yes' if ex.verify_certificate(1e-7) else 'NO'})"
        )
        blocking = cert.active_bounds(spec.bounds, g.m, top=3)
        if blocking:
            lines.append("  blocking bounds: " + ", ".join(f"{label} ({w:.3g})" for label, w in blocking))
    opt = analysis.optimization
    if opt is not None:
        lines.append(f"  optimization  : {opt.status}  objective = {opt.objective:.10g}   [{opt.iterations} it]")
        if opt.force is not None:
            lines.append("    contact  model   x1 (t1)      x2 (t2)      x3 (normal)  x4 (torsion)")
            tiny = 1e-12 * float(np.abs(opt.force).max(initial=0.0))
            for i, (c, xi) in enumerate(zip(g.contacts, g.split(opt.force))):
                cells = "".join(f"{(v if abs(v) > tiny else 0.0):12.6g} " for v in xi)
                lines.append(f"    {i:<7d}  {c.model:5}  {cells}")
            tau = opt.joint_torques
            if tau is not None:
                names = spec.joint_names or tuple(f"q{j}" for j in range(len(tau)))
                hi = spec.bounds.effort_upper
                lines.append("    joint torques [N m] (use of limit):")
                for name, value, limit in zip(names, tau, hi if hi is not None else [np.inf] * len(tau)):
                    use = f"{abs(value) / limit:6.1%}" if np.isfinite(limit) and limit > 0 else "   -  "
                    lines.append(f"      {name:20s} {value:12.6g}  {use}")
    return "\n".join(lines)


def _collision_lines(spec: GraspSpec) -> list[str]:
    """The hand's penetrating links (depth > 0) and those within the report distance."""
    if spec.collisions is None:
        return []
    inside = [c for c in spec.collisions if c["depth"] > 0]
    near = [c for c in spec.collisions if c["depth"] <= 0]
    if not inside:
        words = f"none ({len(near)} link(s) within 1 mm)" if near else "none"
        return [f"  collisions    : {words}"]
    pairs = ", ".join(f"{c['link']} in {c['other']} by {c['depth'] * 1000:.2f} mm" for c in inside)
    return [f"  collisions    : {pairs}  -- links pass through: not a valid grasp as posed"]


def _vec(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
