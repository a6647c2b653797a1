"""handgrasp's contact models as MuJoCo contact parameters, and MuJoCo's contact forces read
back in handgrasp's contact frames.

With elliptic friction cones (``option.cone = elliptic``) MuJoCo's contact of ``condim`` 3 is
handgrasp's ``pcwf`` cone, ``sqrt(x1^2 + x2^2) <= mu x3``, and ``condim`` 4 with friction
``[mu, mu, mu_t]`` is the ``sfce`` cone, ``sqrt((x1^2 + x2^2) / mu^2 + x4^2 / mu_t^2) <= x3``
(MuJoCo's torsional coefficient is a length, as ``mu_t``). The linear soft finger ``sfcl``
(``sqrt(x1^2 + x2^2)/mu + |x4|/mu_t <= x3``: the two parts added, not combined elliptically)
has no MuJoCo counterpart: asking for it raises
:class:`~handgrasp.core.exceptions.SimulationError`.

MuJoCo writes a contact's force in its own frame (rows: normal from geom1 to geom2, two
tangents), as the force geom1 applies to geom2: normal, two tangential components, then the
torque about the normal. :func:`wrench_on_object` turns it into the force and the torque about
the normal that the hand applies to the object (base frame), :func:`in_contact_frame` into
``x = (x1, x2, x3[, x4])`` in a handgrasp frame ``[t1 t2 n]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.exceptions import SimulationError

#: MuJoCo's contact dimension of each handgrasp contact model that has one.
MUJOCO_CONDIM = {"pcwf": 3, "sfce": 4}


@dataclass(frozen=True)
class ContactParameters:
    """One contact pair's MuJoCo parameters: ``condim`` and ``friction`` (MuJoCo's five
    coefficients: two tangential [-], torsional [m], two rolling [m])."""

    condim: int
    friction: tuple[float, float, float, float, float]


def contact_parameters(model: str, mu: float, mu_t: float | None, where: str = "contacts") -> ContactParameters:
    """The MuJoCo parameters of a handgrasp contact: ``pcwf`` -> condim 3, friction ``mu``;
    ``sfce`` -> condim 4, friction ``[mu, mu, mu_t]``; ``sfcl`` raises
    :class:`~handgrasp.core.exceptions.SimulationError` (no MuJoCo counterpart)."""
    if model == "sfcl":
        raise SimulationError(
            f"{where}.model",
            model,
            "the linear soft finger has no MuJoCo counterpart (MuJoCo combines sliding and torsional friction "
            "elliptically, as sfce; sfcl adds them); simulate with model sfce, or pcwf",
        )
    if model not in MUJOCO_CONDIM:
        known = sorted(MUJOCO_CONDIM)
        raise SimulationError(f"{where}.model", model, f"unknown contact model; MuJoCo simulates {known}")
    torsion = 0.0 if model == "pcwf" else float(mu_t or 0.0)
    return ContactParameters(MUJOCO_CONDIM[model], (float(mu), float(mu), torsion, 0.0, 0.0))


def wrench_on_object(frame: np.ndarray, force: np.ndarray, object_is_geom2: bool) -> tuple[np.ndarray, np.ndarray]:
    """The force [N] and the torque about the normal [N m] (base frame) that a MuJoCo contact
    applies to the object. frame: ``contact.frame`` (9 numbers, rows normal, tangent 1,
    tangent 2); force: ``mj_contactForce``'s 6 numbers (normal, tangents, torsion, rolling);
    object_is_geom2: whether the object is the contact's second geom (the force's receiver)."""
    R = np.asarray(frame, dtype=float).reshape(3, 3)
    f = np.asarray(force, dtype=float)
    linear = R.T @ f[:3]
    torque = R[0] * f[3]
    sign = 1.0 if object_is_geom2 else -1.0
    return sign * linear, sign * torque


def in_contact_frame(frame: np.ndarray, force: np.ndarray, torque: np.ndarray, dim: int) -> np.ndarray:
    """``x`` (``dim`` components) of a force [N] and a torque [N m] (base frame) in the
    handgrasp contact frame ``frame = [t1 t2 n]`` (columns): ``(t1.f, t2.f, n.f[, n.torque])``."""
    R = np.asarray(frame, dtype=float)
    x = R.T @ np.asarray(force, dtype=float)
    if dim == 4:
        x = np.append(x, R[:, 2] @ np.asarray(torque, dtype=float))
    return x
