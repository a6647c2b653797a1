"""The questions of a stance: can the robot stand (and which joint stops it), its torque-optimal
contact forces, the payload on its base and the push it resists (with the limiting joint), and
the least friction that still lets it stand.

:func:`analyze_stance` runs :func:`~handgrasp.core.analyze.analyze` on the stance's spec (the
same problems and JSON as a hand grasp) and adds the stance's own answers under ``stance``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.analyze import Analysis, Payload, analyze, format_table, payload_capacity
from ..core.exceptions import HandgraspError
from ..core.problems import ExistenceProblem, describe_bound
from ..core.results import ExistenceResult
from ..core.spec import GraspSpec
from ..solvers import Solver, get_solver
from .stance import Stance

#: The friction bracket [-] and its resolution for :func:`least_friction`.
FRICTION_RANGE = (1e-3, 10.0)
FRICTION_TOLERANCE = 1e-4

#: The share of a certificate's gap a bound row must carry to be named as limiting.
LIMITING_SHARE = 0.01


@dataclass(frozen=True, eq=False)
class Friction:
    """The least common Coulomb coefficient ``mu`` [-] at which the stance still exists
    (every contact at that ``mu``), to ``tolerance``; ``status``: ``optimal``, ``at_lower``
    (it stands at the bracket's lower end), ``none`` (not even at the upper end), or the
    status of a solve that gave no answer; rounds: existence solves."""

    mu: float
    status: str
    rounds: int
    tolerance: float

    def to_json(self) -> dict[str, Any]:
        return {
            "mu": self.mu if math.isfinite(self.mu) else None,
            "status": self.status,
            "rounds": self.rounds,
            "tolerance": self.tolerance,
        }


def least_friction(
    spec: GraspSpec,
    solver: str | Solver = "auto",
    bracket: tuple[float, float] = FRICTION_RANGE,
    tolerance: float = FRICTION_TOLERANCE,
) -> Friction:
    """Bisection on the common ``mu`` of every contact: the least one at which the task wrench
    exists within the cones and the bounds (existence is monotone in ``mu``: a larger cone
    holds every force of a smaller one)."""
    assert spec.wrench is not None
    backend = get_solver(solver)
    reference: list[Solver] = []
    lo, hi = bracket
    rounds = 0

    def stands(mu: float) -> bool | str:
        """True / False, or the status of a solve that decided neither."""
        nonlocal rounds
        problem = ExistenceProblem(spec.grasp.with_friction(mu), spec.bounds, spec.wrench)
        r = backend.existence(problem)
        rounds += 1
        if not decided(r) and backend.name != "cvxpy":  # near mu* a barrier may stall: ask the reference
            try:
                reference[:] = reference or [get_solver("cvxpy")]
            except HandgraspError:
                return r.status
            r = reference[0].existence(problem)
            rounds += 1
        return bool(r.feasible) if decided(r) else r.status

    top = stands(hi)
    if not isinstance(top, bool):
        return Friction(math.nan, top, rounds, tolerance)
    if not top:
        return Friction(math.nan, "none", rounds, tolerance)
    if stands(lo) is True:
        return Friction(lo, "at_lower", rounds, tolerance)
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        verdict = stands(mid)
        if not isinstance(verdict, bool):
            return Friction(math.nan, verdict, rounds, tolerance)
        if verdict:
            hi = mid
        else:
            lo = mid
    return Friction(hi, "optimal", rounds, tolerance)


def decided(result: ExistenceResult) -> bool:
    """True when an existence result settles the question: a force that rechecks within the
    cones and the bounds (even if the margin's maximization stopped early), or a "no"."""
    if result.feasible and result.force is not None:
        check = result.check()
        return check is not None and check.ok(scale=max(1.0, float(abs(result.problem.wrench).max())))
    return result.status == "infeasible"


def limiting_bounds(
    result: ExistenceResult | None, joints: tuple[str, ...], names: tuple[str, ...], share: float = LIMITING_SHARE
) -> tuple[tuple[str, float], ...]:
    """The bounds a "no" is blamed on, in words (``FL_calf_joint upper``), with their multipliers
    (largest first: the limit whose raise helps most): the bound rows ``i`` of the certificate's
    ``y.F - nu.b > 0`` whose term ``nu_i |b_i|`` is at least ``share`` of ``|y.F| + sum nu |b|``;
    empty when the cones and the contact geometry alone block the wrench (the robot would tip
    over or slide)."""
    if result is None or result.feasible or result.certificate is None or not result.certificate.nu.size:
        return ()
    cert, problem = result.certificate, result.problem
    _, b, labels = problem.bounds.inequalities(problem.grasp.m)
    terms = cert.nu * np.abs(b)
    total = abs(float(cert.y @ problem.wrench)) + float(terms.sum())
    order = np.argsort(-cert.nu)  # the largest shadow price first: raising that limit helps most
    return tuple(
        (describe_bound(labels[i], joints, problem.grasp, names), float(cert.nu[i]))
        for i in order
        if total > 0 and terms[i] >= share * total
    )


def _joints_of(limiting: tuple[tuple[str, float], ...], joints: tuple[str, ...]) -> list[str]:
    return [name.rsplit(" ", 1)[0] for name, _ in limiting if name.rsplit(" ", 1)[0] in joints]


@dataclass(frozen=True, eq=False)
class StanceAnalysis:
    """The answers of a stance: the core :class:`~handgrasp.core.analyze.Analysis` (closure,
    existence, MAXDET, payload on the base), whether it stands and what limits it, the push
    capacity (:class:`~handgrasp.core.analyze.Payload` in newtons) and the least friction."""

    stance: Stance
    analysis: Analysis
    limiting: tuple[tuple[str, float], ...]
    push: Payload | None
    friction: Friction | None
    payload_limiting: tuple[tuple[str, float], ...] = ()
    push_limiting: tuple[tuple[str, float], ...] = ()

    @property
    def can_stand(self) -> bool:
        ex = self.analysis.existence
        return bool(ex is not None and ex.feasible)

    @property
    def limiting_joints(self) -> tuple[str, ...]:
        return tuple(_joints_of(self.limiting, self.stance.joint_names))

    @property
    def answered(self) -> bool:
        return self.analysis.answered and (self.push is None or self.push.capacity.answered)

    def to_json(self, matrices: bool = False) -> dict[str, Any]:
        out = self.analysis.to_json(matrices=matrices)
        joints = self.stance.joint_names

        def blame(limiting: tuple[tuple[str, float], ...]) -> dict[str, Any]:
            return {
                "limiting_joints": _joints_of(limiting, joints),
                "limiting": [{"bound": name, "multiplier": w} for name, w in limiting],
            }

        push = payload = None
        if self.push is not None:
            link, point, u = self.stance.push_direction  # type: ignore[misc]
            push = {"force": _num(self.push.mass), "status": self.push.status, **blame(self.push_limiting)}
            push.update({"link": link, "point": point.tolist(), "direction": u.tolist()})
        p = self.analysis.payload
        if p is not None:
            link, point = self.stance.payload_point  # type: ignore[misc]
            payload = {"mass": _num(p.mass), "status": p.status, **blame(self.payload_limiting)}
            payload.update({"link": link, "point": point.tolist()})
        out["stance"] = {
            "can_stand": self.can_stand,
            "limiting_joints": list(self.limiting_joints),
            "limiting": [{"bound": name, "multiplier": w} for name, w in self.limiting],
            "mass": self.stance.mass,
            "center_of_mass": self.stance.com.tolist(),
            "contacts": list(self.stance.contact_names),
            "payload": payload,
            "push": push,
            "least_friction": None if self.friction is None else self.friction.to_json(),
            "note": self.stance.robot.note,
        }
        return out

    def table(self) -> str:
        """The hand table (without its payload lines: the stance's own, filtered, follow) and
        the stance's answers."""
        lines = [format_table(dataclasses.replace(self.analysis, payload=None))]
        st = self.stance
        lines.append(f"  robot         : {st.robot.name}, {st.mass:.6g} kg, CoM {_vec(st.com)} m")
        lines.append(f"  contacts      : {', '.join(st.contact_names)}")
        if self.analysis.payload is not None:
            link, _ = st.payload_point  # type: ignore[misc]
            p = self.analysis.payload
            lines.append(f"  payload       : {p.mass:.6g} kg at {link}   [{p.status}]")
            lines.append(f"    limited by  : {_words(self.payload_limiting)}")
        if self.can_stand:
            lines.append("  can it stand  : yes")
        else:
            why = ", ".join(f"{name} ({w:.3g})" for name, w in self.limiting)
            why = f"limited by {why}" if why else "no joint limit binds: the contacts (support area, friction) cannot"
            lines.append(f"  can it stand  : no   {why}")
        if self.push is not None:
            p = self.push
            link, _, u = st.push_direction  # type: ignore[misc]
            lines.append(f"  push capacity : {p.mass:.6g} N along {_vec(u)} at {link}   [{p.status}]")
            lines.append(f"    limited by  : {_words(self.push_limiting)}")
        if self.friction is not None:
            f = self.friction
            mu = f"{f.mu:.4g}" if math.isfinite(f.mu) else "-"
            lines.append(f"  least friction: mu = {mu}   [{f.status}, {f.rounds} solves]")
        return "\n".join(lines)


def analyze_stance(
    stance: Stance, solver: str | Solver = "auto", source: str = "", friction: bool = True, description: str = ""
) -> StanceAnalysis:
    """Every question of a stance with one backend (see the module's docstring); ``friction``:
    also the least friction (a bisection of existence problems)."""
    backend = get_solver(solver)
    spec = dataclasses.replace(stance.to_spec(source), description=description)
    analysis = analyze(spec, backend, payload=True)
    names, joints = stance.contact_names, stance.joint_names
    limiting = limiting_bounds(analysis.existence, joints, names)
    push = None
    task = stance.push_task()
    if task is not None:
        push = payload_capacity(dataclasses.replace(spec, payload=task), backend)
    least = least_friction(spec, backend) if friction and spec.wrench is not None else None
    return StanceAnalysis(
        stance,
        analysis,
        limiting,
        push,
        least,
        payload_limiting=limiting_bounds(analysis.payload.above if analysis.payload else None, joints, names),
        push_limiting=limiting_bounds(push.above if push else None, joints, names),
    )


def _words(limiting: tuple[tuple[str, float], ...]) -> str:
    if not limiting:
        return "no joint limit: the contacts (support area, friction) give out first"
    return ", ".join(f"{name} ({w:.3g})" for name, w in limiting)


def _num(v: float) -> float | str | None:
    return v if math.isfinite(v) else ("inf" if v > 0 else ("-inf" if v < 0 else None))


def _vec(v: Any) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
