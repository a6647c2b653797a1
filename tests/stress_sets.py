"""Seeded stress sets for the robustness tests and ``analysis/stress.py`` (issue 7).

Each family yields ``StressCase`` objects: a grasp, an object wrench, bounds, and a label.
The reference is cvxpy (SOC form, Clarabel) at tight tolerances; a native answer is *wrong*
when the reference margin is clear of zero (relative ``CLEAR``) and the yes/no differs while
native claims an answer (status ``optimal`` or ``infeasible``).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from handgrasp import Bounds, Contact, Grasp

MODELS = ("pcwf", "sfce", "sfcl")
#: relative size of a margin "clear of zero"
CLEAR = 1e-6


@dataclass(frozen=True, eq=False)
class StressCase:
    family: str
    label: str
    grasp: Grasp
    wrench: np.ndarray
    bounds: Bounds
    scale: float  # force scale [N] against which margins are judged


def _sphere_contacts(
    rng: np.random.Generator,
    k: int,
    radius: float = 1.0,
    mu_range: tuple[float, float] = (0.3, 1.0),
    mu_t_range: tuple[float, float] = (0.01, 0.2),
    log_friction: bool = False,
    points: np.ndarray | None = None,
) -> Grasp:
    contacts = []
    for i in range(k):
        if points is None:
            p = rng.normal(size=3)
            p /= np.linalg.norm(p)
        else:
            p = points[i] / np.linalg.norm(points[i])
        model = str(rng.choice(MODELS))
        if log_friction:
            mu = float(np.exp(rng.uniform(*np.log(mu_range))))
            mu_t = float(np.exp(rng.uniform(*np.log(mu_t_range))))
        else:
            mu = rng.uniform(*mu_range)
            mu_t = rng.uniform(*mu_t_range)
        contacts.append(Contact(radius * p, -p, model, mu, None if model == "pcwf" else mu_t * radius))
    return Grasp(tuple(contacts))


def _interior(rng: np.random.Generator, grasp: Grasp, scale: float = 1.0, fill: float = 0.5) -> np.ndarray:
    parts = []
    for c in grasp.contacts:
        x3 = scale * rng.uniform(0.3, 1.0)
        v = rng.normal(size=3)
        v *= fill * rng.uniform() / np.linalg.norm(v)
        if c.model == "pcwf":
            parts.append([c.mu * x3 * v[0], c.mu * x3 * v[1], x3])
        else:
            parts.append([0.5 * c.mu * x3 * v[0], 0.5 * c.mu * x3 * v[1], x3, 0.5 * c.mu_t * x3 * v[2]])
    return np.concatenate(parts)


def _two_wrenches(rng, grasp, scale):
    """A wrench from inside the cones, and a random one (often infeasible)."""
    return [grasp.G @ _interior(rng, grasp, scale), rng.normal(size=6) * scale]


def family_contacts(rng: np.random.Generator, n: int) -> Iterator[StressCase]:
    """2 to 50 contacts, mixed models, no bounds or a box."""
    for i in range(n):
        k = int(np.round(np.exp(rng.uniform(np.log(2), np.log(50)))))
        g = _sphere_contacts(rng, k)
        bounds = Bounds(-3.0, 3.0) if i % 2 else Bounds()
        for j, F in enumerate(_two_wrenches(rng, g, 1.0)):
            yield StressCase("contacts", f"k={k} #{i}.{j}", g, F, bounds, 1.0)


def family_friction(rng: np.random.Generator, n: int) -> Iterator[StressCase]:
    """mu from 0.01 to 2, mu_t from 1e-4 to 0.5 (log-uniform), and mixtures."""
    for i in range(n):
        k = int(rng.integers(2, 7))
        g = _sphere_contacts(rng, k, mu_range=(0.01, 2.0), mu_t_range=(1e-4, 0.5), log_friction=True)
        for j, F in enumerate(_two_wrenches(rng, g, 1.0)):
            yield StressCase("friction", f"#{i}.{j}", g, F, Bounds(-5.0, 5.0) if j else Bounds(), 1.0)


def family_magnitude(rng: np.random.Generator, n: int) -> Iterator[StressCase]:
    """Wrench magnitudes and bounds from 1e-6 to 1e6 N."""
    for i in range(n):
        scale = float(10.0 ** rng.uniform(-6, 6))
        g = _sphere_contacts(rng, int(rng.integers(2, 6)))
        bounds = Bounds(-3.0 * scale, 3.0 * scale) if i % 2 else Bounds()
        for j, F in enumerate(_two_wrenches(rng, g, scale)):
            yield StressCase("magnitude", f"scale={scale:.1e} #{i}.{j}", g, F, bounds, scale)


def family_length(rng: np.random.Generator, n: int) -> Iterator[StressCase]:
    """Positions from 1e-3 to 10 m; the same grasp in m and in mm (wrench torques scaled)."""
    for i in range(n):
        radius = float(10.0 ** rng.uniform(-3, 1))
        k = int(rng.integers(2, 6))
        seed = int(rng.integers(1 << 30))
        for unit, factor in (("m", 1.0), ("mm", 1000.0)):
            local = np.random.default_rng(seed)
            g = _sphere_contacts(local, k, radius=radius * factor)
            F = g.G @ _interior(local, g)
            yield StressCase("length", f"r={radius:.1e} {unit} #{i}", g, F, Bounds(), 1.0)
            F2 = local.normal(size=6) * np.array([1, 1, 1, radius * factor, radius * factor, radius * factor])
            yield StressCase("length", f"r={radius:.1e} {unit} random #{i}", g, F2, Bounds(-3.0, 3.0), 1.0)


def family_degenerate(rng: np.random.Generator, n: int) -> Iterator[StressCase]:
    """Contacts almost on a line or in a plane, two almost at one point, G nearly rank deficient."""
    for i in range(n):
        kind = i % 4
        k = int(rng.integers(3, 6))
        eps = float(10.0 ** rng.uniform(-9, -3))
        if kind == 0:  # almost on a great circle's diameter line: points near +-x
            pts = np.array([[(-1) ** j, eps * rng.normal(), eps * rng.normal()] for j in range(k)])
        elif kind == 1:  # in a plane (the equator), slightly off
            a = rng.uniform(0, 2 * np.pi, size=k)
            pts = np.column_stack([np.cos(a), np.sin(a), eps * rng.normal(size=k)])
        elif kind == 2:  # two contacts almost at the same point
            pts = rng.normal(size=(k, 3))
            pts[1] = pts[0] + eps * rng.normal(size=3)
        else:  # two antipodal pcwf contacts plus a tiny third: rank near 5
            pts = np.array(
                [[0, 0, 1.0], [0, 0, -1.0], [eps, 0, 1.0]] + [list(rng.normal(size=3)) for _ in range(k - 3)]
            )
        g = _sphere_contacts(rng, k, points=pts)
        for j, F in enumerate(_two_wrenches(rng, g, 1.0)):
            yield StressCase(
                "degenerate", f"kind={kind} eps={eps:.0e} #{i}.{j}", g, F, Bounds(-3.0, 3.0) if j else Bounds(), 1.0
            )


def family_boundary(rng: np.random.Generator, n: int, capacity) -> Iterator[StressCase]:
    """Box bounds barely feasible and barely infeasible: F = (1 -+ 1e-6) s* d, s* from ``capacity``.

    capacity(grasp, direction, bounds) -> s* (the reference's wrench capacity).
    """
    for i in range(n):
        g = _sphere_contacts(rng, int(rng.integers(3, 6)))
        bounds = Bounds(-2.0, 2.0)
        d = rng.normal(size=6)
        s = capacity(g, d, bounds)
        if not np.isfinite(s) or s <= 1e-6:  # a zero capacity has no "barely" either side
            continue
        for sign in (-1, 1):
            F = (1 + sign * 1e-6) * s * d
            yield StressCase("boundary", f"{'in' if sign < 0 else 'out'} #{i}", g, F, bounds, float(np.abs(F).max()))


FAMILIES = {
    "contacts": family_contacts,
    "friction": family_friction,
    "magnitude": family_magnitude,
    "length": family_length,
    "degenerate": family_degenerate,
}


@dataclass(frozen=True)
class Verdict:
    """How native's answer to one question compares with the reference's."""

    question: str  # "closure", "existence" or "optimization"
    outcome: str  # "agree", "undecided" (native said it could not decide), "wrong", "unclear" (reference)
    detail: str = ""


ANSWER_STATUSES = ("optimal", "infeasible")


def judge(case: StressCase, native, reference) -> list[Verdict]:
    """Native against the reference on force closure, existence and (where feasible) MAXDET."""
    from handgrasp import ExistenceProblem, ForceClosureProblem, OptimizationProblem

    verdicts = []
    fp = ForceClosureProblem(case.grasp)
    a, b = native.force_closure(fp), reference.force_closure(fp)
    verdicts.append(_decision("closure", a.has_force_closure, b.has_force_closure, a.status, b.margin, 1.0, a.margin))
    ep = ExistenceProblem(case.grasp, case.bounds, case.wrench)
    a, b = native.existence(ep), reference.existence(ep)
    v = _decision("existence", a.feasible, b.feasible, a.status, b.margin, case.scale, a.margin)
    if v.outcome == "agree":
        if a.feasible and not a.check().ok(1e-6, case.scale):
            v = Verdict("existence", "wrong", f"force fails its recheck {a.check()}")
        if not a.feasible and not a.verify_certificate():
            v = Verdict("existence", "wrong", "certificate does not verify")
    verdicts.append(v)
    if a.feasible and b.feasible and a.margin > CLEAR * case.scale:
        op = OptimizationProblem(case.grasp, case.bounds, case.wrench)
        a, b = native.optimization(op), reference.optimization(op)
        if b.status != "optimal":
            verdicts.append(Verdict("optimization", "unclear", f"reference {b.status}"))
        elif a.status != "optimal":
            verdicts.append(Verdict("optimization", "undecided", f"native {a.status}"))
        else:
            from handgrasp.solvers.native.solver import objective_value

            # native must be as good as the reference's force, evaluated exactly
            ref_value = objective_value(op, b.force)
            gap = a.objective - min(b.objective, ref_value)
            tol = 1e-6 * max(1.0, abs(b.objective))
            ok = gap <= tol and a.check().ok(1e-6, case.scale)
            verdicts.append(Verdict("optimization", "agree" if ok else "wrong", f"objective gap {gap:.2e}"))
    return verdicts


def _decision(question, native_yes, ref_yes, native_status, ref_margin, scale, native_margin) -> Verdict:
    if native_status not in ANSWER_STATUSES:
        return Verdict(question, "undecided", f"native status {native_status}")
    if np.isnan(ref_margin):  # the reference gave no answer: nothing to agree with (counted by the tests)
        return Verdict(question, "unclear", "reference margin nan")
    if not np.isfinite(ref_margin) or abs(ref_margin) <= CLEAR * max(scale, 1e-300):
        return Verdict(question, "agree" if native_yes == ref_yes else "unclear", f"reference margin {ref_margin:.2e}")
    if bool(native_yes) == bool(ref_yes):
        return Verdict(question, "agree")
    return Verdict(
        question, "wrong", f"native {native_yes} (margin {native_margin:.3e}), reference {ref_yes} ({ref_margin:.3e})"
    )
