"""The three questions for one grasp spec, as the JSON object of docs/json_output.md and as a table."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..solvers import Solver, get_solver
from .problems import CapacityProblem, ExistenceProblem, ForceClosureProblem, OptimizationProblem, describe_bound
from .results import (
    ANSWERED,
    OPTIMAL,
    CapacityResult,
    ExistenceResult,
    ForceClosureResult,
    OptimizationResult,
)
from .spec import GraspSpec

# ANSWERED (results.py): statuses that answer the question asked (anything else exits 3 in the CLI).


#: The mass just above the payload capacity ``s`` whose existence certificate names the limiting
#: bounds: ``s + (factor - 1) max(|s|, 1e-9)``, as in the sweep's ``capacity`` analyses.
PAYLOAD_FACTOR = 1.01


@dataclass(frozen=True, eq=False)
class Payload:
    """The payload capacity of a hand grasp along gravity and what limits it.

    mass: the largest object mass [kg] the grasp holds against gravity within the cones and
    the bounds (``inf`` when nothing limits it); force: its weight ``mass |g|`` [N]; status:
    the capacity problem's; limiting: the bounds with the largest multipliers of the existence
    certificate at ``PAYLOAD_FACTOR`` times the capacity (``f0_j1 upper``, ``f1.normal upper``,
    or ``friction cones`` when no bound is active), with the multipliers; limiting_joints: the
    joints among them; note: a warning on the limits used ('' when none).
    """

    mass: float
    force: float
    status: str
    limiting: tuple[tuple[str, float], ...]
    limiting_joints: tuple[str, ...]
    note: str
    capacity: CapacityResult
    above: ExistenceResult | None

    def to_json(self) -> dict[str, Any]:
        def num(v: float) -> float | str | None:
            return v if math.isfinite(v) else ("inf" if v > 0 else ("-inf" if v < 0 else None))

        return {
            "mass": num(self.mass),
            "force": num(self.force),
            "status": self.status,
            "limiting_joints": list(self.limiting_joints),
            "limiting": [{"bound": name, "multiplier": w} for name, w in self.limiting],
            "note": self.note,
        }


def payload_capacity(spec: GraspSpec, solver: str | Solver = "auto", **options: Any) -> Payload | None:
    """The payload of a hand grasp spec (:class:`Payload`; None without a payload question):
    :class:`~handgrasp.core.problems.CapacityProblem` along the object's weight per kg, then
    force existence just above the capacity, whose certificate names the limiting bounds."""
    task = spec.payload
    if task is None:
        return None
    backend = get_solver(solver, **options)
    grasp, bounds = spec.grasp, spec.bounds
    cap = backend.capacity(CapacityProblem(grasp, bounds, task.direction, task.base))
    s = float(cap.capacity)
    limiting: tuple[tuple[str, float], ...] = ()
    above = None
    if cap.status == OPTIMAL and math.isfinite(s):
        s_above = s + (PAYLOAD_FACTOR - 1.0) * max(abs(s), 1e-9)
        above = backend.existence(ExistenceProblem(grasp, bounds, task.base + s_above * task.direction))
        if not above.feasible and above.certificate is not None:
            top = above.certificate.active_bounds(bounds, grasp.m, top=3)
            limiting = tuple((describe_bound(label, task.joints, grasp, task.fingers), w) for label, w in top)
            limiting = limiting or (("friction cones", 0.0),)
    joints = tuple(name.rsplit(" ", 1)[0] for name, _ in limiting if name.rsplit(" ", 1)[0] in task.joints)
    return Payload(s, s * task.gravity, cap.status, limiting, joints, task.note, cap, above)


@dataclass(frozen=True, eq=False)
class Analysis:
    """Force closure, and for a given wrench existence and optimization, of one spec; for a
    hand grasp asked for it, the payload along gravity (:class:`Payload`)."""

    spec: GraspSpec
    solver: str
    force_closure: ForceClosureResult
    existence: ExistenceResult | None
    optimization: OptimizationResult | None
    payload: Payload | None = None

    @property
    def answered(self) -> bool:
        """True when every problem asked for got an answer (not an iteration limit or error)."""
        results = [self.force_closure, self.existence, self.optimization]
        if self.payload is not None:
            results.append(self.payload.capacity)
        return all(r.status in ANSWERED for r in results if r is not None)

    def to_json(self, matrices: bool = False) -> dict[str, Any]:
        out: dict[str, Any] = {"rank": self.spec.grasp.rank, "force_closure": self.force_closure.to_json()}
        if self.existence is not None:
            out["existence"] = self.existence.to_json()
        if self.optimization is not None:
            out["optimization"] = self.optimization.to_json()
            if self.spec.joint_names is not None and self.optimization.joint_torques is not None:
                out["optimization"]["joint_names"] = list(self.spec.joint_names)
        if self.payload is not None:
            out["payload"] = self.payload.to_json()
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


def analyze(spec: GraspSpec, solver: str | Solver = "auto", payload: bool = False, **options: Any) -> Analysis:
    """Answer the three questions for ``spec`` with one backend; with ``payload``, also the
    payload along gravity of a hand grasp (:func:`payload_capacity`; plain grasps have none)."""
    backend = get_solver(solver, **options)
    closure = backend.force_closure(ForceClosureProblem(spec.grasp))
    existence = optimization = None
    if spec.wrench is not None:
        existence = backend.existence(ExistenceProblem(spec.grasp, spec.bounds, spec.wrench))
        if existence.feasible:
            optimization = backend.optimization(OptimizationProblem(spec.grasp, spec.bounds, spec.wrench, spec.weights))
    load = payload_capacity(spec, backend) if payload else None
    return Analysis(spec, backend.name, closure, existence, optimization, load)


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
        return "\n".join(lines + _payload_lines(analysis.payload))
    lines.append(f"  wrench F      : {_vec(spec.wrench)}")
    ex = analysis.existence
    assert ex is not None
    lines.append(
        f"  existence     : {'yes' if ex.feasible else 'no ':3}  margin t* = {ex.margin:.6g}"
        f"   [{ex.status}, {ex.iterations} it]" + (f"  ({ex.message})" if ex.message else "")
    )
    if ex.certificate is not None and not ex.feasible:
        cert = ex.certificate
        lines.append(
            f"  certificate   : y = {_vec(cert.y)}  (verified: {'yes' if ex.verify_certificate() else 'NO'})"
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
    lines += _payload_lines(analysis.payload)
    return "\n".join(lines)


def _payload_lines(p: Payload | None) -> list[str]:
    if p is None:
        return []
    lines = [f"  payload       : {p.mass:.6g} kg ({p.force:.6g} N along gravity)   [{p.status}]"]
    if p.limiting:
        lines.append("    limited by  : " + ", ".join(f"{name} ({w:.3g})" for name, w in p.limiting))
    if p.note:
        lines.append(f"    note        : {p.note}")
    return lines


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
