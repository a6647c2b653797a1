"""Canonical grasps with known answers, shared by the test modules (as in qpsolvers' tests).

Append new grasps at the end; every function documents the answers that are known for it.
"""

from __future__ import annotations

import numpy as np

from handgrasp import Contact, Grasp

MODELS = ("pcwf", "sfce", "sfcl")


def _contact(position, normal, model: str, mu: float, mu_t: float, t1=None) -> Contact:
    return Contact(
        np.asarray(position, dtype=float),
        np.asarray(normal, dtype=float),
        model,
        mu,
        None if model == "pcwf" else mu_t,
        t1,
    )


def sphere_poles(model: str = "sfce", mu: float = 0.5, mu_t: float = 0.05) -> Grasp:
    """Two fingers at the poles ``(0, 0, +-1)`` of a unit sphere, normals inward.

    Known answers (F = 0):
    - soft fingers: rank 6, force closure; the closure margin is attained by the pure squeeze
      ``x3 = 1/2`` on both (margin ``1/2`` for sfce, ``mu/2`` for sfcl);
    - pcwf: rank 5 (no torque about the axis), no force closure, margin ``mu/2``;
    - MAXDET with weights ``d1, d2``: by symmetry tangential = torsion = 0 and ``x3 = c`` on both,
      ``c = n / (d1 + d2)`` with ``n = 2 * 4`` (sfce: ``ln det = 4 ln c``), ``2 * 7`` (sfcl:
      ``ln det = 7 ln c + 6 ln mu``), ``2 * 3`` (pcwf: ``ln det = 3 ln(mu c)``);
    - torque capacity about z with the box ``|x_l| <= h`` (soft fingers): ``2 mu_t h`` (sfce, and
      sfcl).
    """
    return Grasp(
        (
            _contact([0, 0, 1], [0, 0, -1], model, mu, mu_t),
            _contact([0, 0, -1], [0, 0, 1], model, mu, mu_t),
        )
    )


def equator_triangle(model: str = "pcwf", mu: float = 0.5, mu_t: float = 0.05) -> Grasp:
    """Three fingers at 120 degrees on the equator of a unit sphere, normals inward.

    Known answers:
    - rank 6 and force closure;
    - MAXDET with F = 0 and equal weights ``d``: by the symmetry (rotations by 120 degrees,
      vertical mirror planes through a contact, the equatorial mirror) the optimum is the pure
      squeeze ``x3 = c`` on all three: pcwf ``3 d c - 9 ln(mu c)``, so ``c = 3 / d``;
    - lifting capacity along ``+z`` with the box ``|x_l| <= h`` (pcwf): ``3 mu h`` (each normal
      at ``h``, each vertical friction force at ``mu h``, as long as ``mu <= 1``).
    """
    contacts = []
    for k in range(3):
        a = 2 * np.pi * k / 3
        p = np.array([np.cos(a), np.sin(a), 0.0])
        contacts.append(_contact(p, -p, model, mu, mu_t))
    return Grasp(tuple(contacts))


def single_finger(model: str = "pcwf", mu: float = 0.5, mu_t: float = 0.05) -> Grasp:
    """One finger at ``(0, 0, -1)`` pushing up (``+z``): ``G`` has full column rank, ``x`` unique.

    Known answers: the wrench ``(0, 0, -1, 0, 0, 0)`` (pull the finger) is infeasible, with the
    certificate ``y = (0, 0, -1, 0, 0, 0)``; for pcwf the wrench ``(mu, 0, 1, 0, -mu, 0)`` needs
    ``x = (mu, 0, 1)``, on the cone's boundary (feasible, no interior: MAXDET undefined).
    """
    return Grasp((_contact([0, 0, -1], [0, 0, 1], model, mu, mu_t),))


def random_grasp(rng: np.random.Generator, k: int, models: tuple[str, ...] = MODELS) -> Grasp:
    """``k`` contacts on the unit sphere, inward normals, random models among ``models``,
    ``mu`` in [0.3, 1], ``mu_t`` in [0.01, 0.2] [m], random first tangents."""
    contacts = []
    for _ in range(k):
        p = rng.normal(size=3)
        p /= np.linalg.norm(p)
        model = str(rng.choice(models))
        contacts.append(
            _contact(
                p, -p, model, rng.uniform(0.3, 1.0), rng.uniform(0.01, 0.2), rng.normal(size=3)
            )
        )
    return Grasp(tuple(contacts))


def random_interior_force(
    rng: np.random.Generator,
    grasp: Grasp,
    fill: float = 0.5,
    normal_range: tuple[float, float] = (0.5, 2.0),
) -> np.ndarray:
    """A contact wrench strictly inside every cone: the cone "radius" used is ``fill < 1`` of the
    allowed one, from the physical inequalities of the cone table of docs/concepts.md (not from the LMIs)."""
    parts = []
    for c in grasp.contacts:
        x3 = rng.uniform(*normal_range)
        r = fill * rng.uniform(0.0, 1.0)
        angle = rng.uniform(0, 2 * np.pi)
        if c.model == "pcwf":
            parts.append([c.mu * r * x3 * np.cos(angle), c.mu * r * x3 * np.sin(angle), x3])
            continue
        assert c.mu_t is not None
        if c.model == "sfce":
            v = rng.normal(size=3)
            v *= r / np.linalg.norm(v)  # (x1/mu, x2/mu, x4/mu_t) = x3 * v, |v| = r < 1
            parts.append([c.mu * x3 * v[0], c.mu * x3 * v[1], x3, c.mu_t * x3 * v[2]])
        else:
            share = rng.uniform(0, 1)  # |x_t|/mu + |x4|/mu_t = r x3
            xt = c.mu * share * r * x3
            x4 = c.mu_t * (1 - share) * r * x3 * rng.choice([-1.0, 1.0])
            parts.append([xt * np.cos(angle), xt * np.sin(angle), x3, x4])
    return np.concatenate(parts)
