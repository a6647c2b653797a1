"""Contacts: where a finger touches the object, its frame and its friction model."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .exceptions import InvalidInputError
from .validate import is_number, require_numbers
from .vectors import cross

ContactModel = Literal["pcwf", "sfce", "sfcl"]

#: Number of contact wrench components ``m_i`` of each model.
MODEL_DIMS: dict[str, int] = {"pcwf": 3, "sfce": 4, "sfcl": 4}
MODEL_NAMES: dict[str, str] = {
    "pcwf": "point contact with friction",
    "sfce": "soft finger, elliptic",
    "sfcl": "soft finger, linear",
}


#: Largest magnitude of a contact position or normal component (beyond it ``|v|^2`` overflows).
MAX_MAGNITUDE = 1e150


def _vector3(name: str, value: object) -> np.ndarray:
    if not isinstance(value, np.ndarray):
        require_numbers(name, value)
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidInputError(name, value, "must be 3 numbers") from err
    if array.shape != (3,):
        raise InvalidInputError(name, value, f"must be 3 numbers, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidInputError(name, value, "must be finite")
    if np.any(np.abs(array) > MAX_MAGNITUDE):  # its square would overflow in norms and cross products
        raise InvalidInputError(name, value, f"must be at most {MAX_MAGNITUDE:g} in magnitude")
    return array


def canonical_tangent(normal: np.ndarray) -> np.ndarray:
    """The canonical first tangent of docs/concepts.md: ``e_k``, ``k = argmin |n_k|``, projected."""
    k = int(np.argmin(np.abs(normal)))
    e = np.zeros(3)
    e[k] = 1.0
    t1 = e - (e @ normal) * normal
    return t1 / np.linalg.norm(t1)


def _positive(name: str, value: object) -> float:
    if type(value) is float and 0.0 < value < math.inf:  # the common case, decided at once
        return value
    if not is_number(value):
        raise InvalidInputError(name, value, "must be a number")
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as err:
        raise InvalidInputError(name, value, "must be a number") from err
    if not math.isfinite(number) or number <= 0.0:
        raise InvalidInputError(name, value, "must be a finite number > 0")
    return number


def friction_parameters(model: str, mu: object, mu_t: object, where: str = "") -> tuple[float, float | None]:
    """``(mu, mu_t)`` of a contact of ``model`` as floats, checked: ``mu > 0``; ``mu_t > 0``,
    required for soft fingers and optional (None) for ``pcwf``. ``where`` prefixes the field
    names of the errors (e.g. ``contacts[2].``)."""
    mu_ = _positive(f"{where}mu", mu)
    if mu_t is None:
        if model != "pcwf":
            raise InvalidInputError(f"{where}mu_t", None, f"is required for model {model}")
        return mu_, None
    return mu_, _positive(f"{where}mu_t", mu_t)


@dataclass(frozen=True, eq=False)
class Contact:
    """One contact on the object.

    position: contact point relative to the object reference point [m]
    normal: inward normal, the direction in which the finger pushes (normalized here)
    model: ``pcwf``, ``sfce`` or ``sfcl``
    mu: Coulomb friction coefficient [-]
    mu_t: torsional friction length, ``|x4| <= mu_t x3`` [m] (soft fingers only)
    t1: optional first tangent axis (projected onto the tangent plane)
    """

    position: np.ndarray
    normal: np.ndarray
    model: str = "pcwf"
    mu: float = 0.5
    mu_t: float | None = None
    t1: np.ndarray | None = None
    frame: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        position = _vector3("position", self.position)
        normal = _vector3("normal", self.normal)
        length = float(np.linalg.norm(normal))
        if length < 1e-12:
            raise InvalidInputError("normal", self.normal, "must be non-zero")
        normal = normal / length
        if not isinstance(self.model, str) or self.model not in MODEL_DIMS:
            raise InvalidInputError("model", self.model, f"unknown contact model; choose one of {sorted(MODEL_DIMS)}")
        mu, mu_t = friction_parameters(self.model, self.mu, self.mu_t)
        if self.t1 is None:
            t1 = canonical_tangent(normal)
            given_t1 = None
        else:
            given_t1 = _vector3("t1", self.t1)
            t1 = given_t1 - (given_t1 @ normal) * normal
            norm_t1 = float(np.linalg.norm(t1))
            if norm_t1 < 1e-9 * max(1.0, float(np.linalg.norm(given_t1))):
                raise InvalidInputError("t1", self.t1, "must not be parallel to the normal")
            t1 = t1 / norm_t1
        frame = np.stack([t1, cross(normal, t1), normal], axis=-1)
        for array in (position, normal, frame) + ((given_t1,) if given_t1 is not None else ()):
            array.setflags(write=False)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "normal", normal)
        object.__setattr__(self, "mu", mu)
        object.__setattr__(self, "mu_t", mu_t)
        object.__setattr__(self, "t1", given_t1)
        object.__setattr__(self, "frame", frame)

    @property
    def dim(self) -> int:
        """Number of wrench components ``m_i`` (3 or 4)."""
        return MODEL_DIMS[self.model]

    @property
    def is_soft(self) -> bool:
        return self.model != "pcwf"

    @property
    def tangent1(self) -> np.ndarray:
        return self.frame[:, 0]

    @property
    def tangent2(self) -> np.ndarray:
        return self.frame[:, 1]

    def with_tangent(self, t1: np.ndarray | None) -> Contact:
        """The same contact with another first tangent axis."""
        return Contact(self.position, self.normal, self.model, self.mu, self.mu_t, t1)

    def with_friction(self, mu: float) -> Contact:
        """The same contact with friction coefficient ``mu`` [-] (arrays shared, not re-checked)."""
        mu = _positive("mu", mu)
        other = object.__new__(Contact)
        other.__dict__.update(self.__dict__)
        other.__dict__["mu"] = mu
        return other

    def to_dict(self) -> dict:
        out: dict = {
            "position": self.position.tolist(),
            "normal": self.normal.tolist(),
            "model": self.model,
            "mu": self.mu,
        }
        if self.mu_t is not None:
            out["mu_t"] = self.mu_t
        if self.t1 is not None:
            out["t1"] = self.t1.tolist()
        return out


# ---------------------------------------------------------------------------------------------
# Many contacts at once

_EYE = np.eye(3)


def _frozen(a: np.ndarray) -> np.ndarray:
    if not (isinstance(a, np.ndarray) and a.dtype == float and not a.flags.writeable):
        a = np.array(a, dtype=float)
        a.setflags(write=False)
    return a


def contact_frames(normals: np.ndarray, t1: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals ``(..., k, 3)`` and frames ``[t1 t2 n]`` ``(..., k, 3, 3)`` (columns) of many
    contacts, as :class:`Contact` builds them: the canonical first tangent
    (:func:`canonical_tangent`) unless ``t1`` gives one, projected onto the tangent plane and
    normalized. ``t1``: None, or an array shaped like ``normals`` whose rows of NaN mean "none
    given". The normals must be finite and non-zero (not checked); a given ``t1`` along its
    normal raises :class:`InvalidInputError` naming ``contacts[i].t1``.

    Every sum is written out in one order (``(a0 b0 + a1 b1) + a2 b2``), so a few contacts
    (:data:`SCALAR_CONTACTS` or fewer, one grasp) go through plain floats, without NumPy's
    per-call costs, and give the same numbers, to the bit, as many contacts at once."""
    normals = np.asarray(normals, dtype=float)
    if normals.ndim == 2 and normals.shape[0] <= SCALAR_CONTACTS:
        return _frames_scalar(normals, None if t1 is None else np.asarray(t1, dtype=float))
    x, y, z = normals[..., 0], normals[..., 1], normals[..., 2]
    n = normals / np.sqrt(x * x + y * y + z * z)[..., None]
    e = _EYE[np.argmin(np.abs(n), axis=-1)]  # e_k, k = argmin |n_k| (the first on ties)
    given = None
    if t1 is not None:
        t1 = np.asarray(t1, dtype=float)
        mask = ~np.isnan(t1).any(axis=-1)
        if mask.any():
            given = np.argwhere(mask)
            e[mask] = t1[mask]
    dot = e[..., 0] * n[..., 0] + e[..., 1] * n[..., 1] + e[..., 2] * n[..., 2]
    t = e - dot[..., None] * n
    length = np.sqrt(t[..., 0] * t[..., 0] + t[..., 1] * t[..., 1] + t[..., 2] * t[..., 2])
    if given is not None:
        assert t1 is not None
        for where in given:
            w = tuple(where)
            _check_tangent(float(length[w]), t1[w], w[-1])
    t = t / length[..., None]
    return n, np.stack([t, cross(n, t), n], axis=-1)


#: Contacts of one grasp up to which :func:`contact_frames` (and ``grasp.grasp_maps``) work on
#: plain floats: below this, NumPy's per-call costs exceed the arithmetic.
SCALAR_CONTACTS = 8


def _check_tangent(length: float, given: np.ndarray, i: int) -> None:
    if length < 1e-9 * max(1.0, float(np.linalg.norm(given))):
        raise InvalidInputError(f"contacts[{i}].t1", given.tolist(), "must not be parallel to the normal")


def _frames_scalar(normals: np.ndarray, t1: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`contact_frames` of ``(k, 3)`` normals on floats: the same operations in the same
    order, one contact at a time."""
    k = len(normals)
    ns: list[float] = []
    frames: list[float] = []  # row by row: (t0, b0, n0), (t1, b1, n1), (t2, b2, n2) per contact
    has = [False] * k if t1 is None else (~np.isnan(t1).any(axis=-1)).tolist()
    for i, (x, y, z) in enumerate(normals.tolist()):
        length = math.sqrt(x * x + y * y + z * z)
        n0, n1, n2 = x / length, y / length, z / length
        given = has[i]
        if given:
            e0, e1, e2 = t1[i].tolist()  # type: ignore[index]
        else:  # e_k, k = argmin |n_k| (the first on ties)
            a0, a1, a2 = abs(n0), abs(n1), abs(n2)
            j = 0
            if a1 < a0:
                j = 1
            if a2 < (a0, a1)[j]:
                j = 2
            e0, e1, e2 = float(j == 0), float(j == 1), float(j == 2)
        dot = e0 * n0 + e1 * n1 + e2 * n2
        t0, t1_, t2 = e0 - dot * n0, e1 - dot * n1, e2 - dot * n2
        tl = math.sqrt(t0 * t0 + t1_ * t1_ + t2 * t2)
        if given:
            _check_tangent(tl, t1[i], i)  # type: ignore[index]
        t0, t1_, t2 = t0 / tl, t1_ / tl, t2 / tl
        b0, b1, b2 = n1 * t2 - n2 * t1_, n2 * t0 - n0 * t2, n0 * t1_ - n1 * t0  # n x t, as vectors.cross
        ns += (n0, n1, n2)
        frames += (t0, b0, n0, t1_, b1, n1, t2, b2, n2)
    return np.array(ns).reshape(k, 3), np.array(frames).reshape(k, 3, 3)


@functools.lru_cache(maxsize=256)
def layout_of(models: tuple[str, ...]) -> ContactLayout:
    """The :class:`ContactLayout` of a tuple of models, built once per distinct tuple (shared:
    do not modify it)."""
    return ContactLayout(models)


class ContactLayout:
    """The contact models of a grasp, checked once, and where each contact's components sit in
    ``x`` (the columns of ``G``, the rows of ``J``): ``trans (k, 3)`` the indices of the
    t1, t2, n components, ``soft (k,)`` the contacts with a torsion component, ``torsion`` its
    indices; ``m`` components in all, ``offsets`` as :attr:`Grasp.offsets`."""

    def __init__(self, models: Sequence[str]) -> None:
        for i, model in enumerate(models):
            if model not in MODEL_DIMS:
                raise InvalidInputError(
                    f"contacts[{i}].model", model, f"unknown contact model; choose one of {sorted(MODEL_DIMS)}"
                )
        dims = [MODEL_DIMS[m] for m in models]
        offsets = np.concatenate([[0], np.cumsum(dims)]).astype(int)
        offsets.setflags(write=False)
        self.models = tuple(models)
        self.k = len(self.models)
        self.m = int(offsets[-1])
        self.offsets = offsets
        self.trans = offsets[:-1, None] + np.arange(3)[None, :]
        self.soft = np.array([d == 4 for d in dims], dtype=bool)
        self.torsion = offsets[:-1][self.soft] + 3
        #: ``trans``, ``torsion`` and ``soft`` as lists, for the loops on plain floats
        self.as_lists = (self.trans.tolist(), self.torsion.tolist(), self.soft.tolist())

    def contacts(
        self,
        positions: np.ndarray,
        normals: np.ndarray,
        frames: np.ndarray,
        mu: Sequence[float],
        mu_t: Sequence[float | None],
        t1: Sequence[np.ndarray | None] | None = None,
    ) -> tuple[Contact, ...]:
        """The :class:`Contact` objects of checked inputs, built without checking them again:
        positions ``(k, 3)`` [m], unit normals and frames from :func:`contact_frames`, ``mu > 0``,
        ``mu_t > 0`` (required for soft fingers), ``t1`` the tangents given (None: none). The
        contacts hold what their constructor would compute from the same data."""
        P, N, F = _frozen(positions), _frozen(normals), _frozen(frames)
        out = []
        for i, model in enumerate(self.models):
            given = None
            if t1 is not None and t1[i] is not None:
                given = np.array(t1[i], dtype=float)
                given.setflags(write=False)
            c = object.__new__(Contact)
            # rows of read-only arrays are read-only views, as the constructor's own arrays
            c.__dict__.update(
                position=P[i],
                normal=N[i],
                model=model,
                mu=float(mu[i]),
                mu_t=None if mu_t[i] is None else float(mu_t[i]),  # type: ignore[arg-type]
                t1=given,
                frame=F[i],
            )
            out.append(c)
        return tuple(out)
