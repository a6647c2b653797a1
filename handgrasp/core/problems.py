"""The grasp problems as data: what is asked, with which bounds. No solver here.

Build, then solve: every backend takes these objects and returns the results of
``results.py``. Bounds are turned into linear inequalities ``A x <= b`` here once.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Literal

import numpy as np

from .exceptions import InvalidInputError
from .grasp import Grasp

Objective = Literal["maxdet", "linear"]


def _array(name: str, value: object, shape: tuple[int, ...] | None = None) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidInputError(name, value, "must be numbers") from err
    if shape is not None and array.shape != shape:
        raise InvalidInputError(name, value, f"must have shape {shape}, got {array.shape}")
    if np.isnan(array).any():
        raise InvalidInputError(name, value, "must not contain NaN")
    array.setflags(write=False)
    return array


def as_wrench(value: object, name: str = "wrench") -> np.ndarray:
    """A finite 6-vector ``(f, tau)`` [N, N m]."""
    try:
        F = np.array(value, dtype=float)
    except (TypeError, ValueError):
        F = None
    if F is None or F.shape != (6,) or not np.isfinite(F).all():  # the messages of the checks below
        F = _array(name, value, (6,))
        raise InvalidInputError(name, value, "must be finite")
    F.setflags(write=False)
    return F


@dataclass(frozen=True, eq=False)
class Bounds:
    """Hard bounds on the contact wrench ``x``.

    force_lower, force_upper: contact-force box ``lo <= x_l <= hi`` [N, N m] (scalars or m-vectors;
        ``-inf``/``inf`` for none)
    jacobian: hand Jacobian ``J (m x n)``, rows in contact-frame order
    gravity: ``g_ext (n,)`` [N m]; effort_lower, effort_upper: ``tau_L, tau_U (n,)`` [N m]
    The effort constraint is ``tau_L <= J^T x + g_ext <= tau_U``.
    """

    force_lower: np.ndarray | float | None = None
    force_upper: np.ndarray | float | None = None
    jacobian: np.ndarray | None = None
    gravity: np.ndarray | None = None
    effort_lower: np.ndarray | None = None
    effort_upper: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("force_lower", "force_upper"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _array(name, value))
        if self.jacobian is None:
            for name in ("gravity", "effort_lower", "effort_upper"):
                if getattr(self, name) is not None:
                    raise InvalidInputError(name, getattr(self, name), "needs a jacobian")
            return
        J = _array("jacobian", self.jacobian)
        if J.ndim != 2 or not np.all(np.isfinite(J)):
            raise InvalidInputError("jacobian", self.jacobian, "must be a finite m x n matrix")
        n = J.shape[1]
        object.__setattr__(self, "jacobian", J)
        g = np.zeros(n) if self.gravity is None else _array("gravity", self.gravity, (n,))
        if not np.all(np.isfinite(g)):
            raise InvalidInputError("gravity", self.gravity, "must be finite")
        object.__setattr__(self, "gravity", g)
        lower = -np.inf * np.ones(n) if self.effort_lower is None else self.effort_lower
        upper = np.inf * np.ones(n) if self.effort_upper is None else self.effort_upper
        lower = _array("effort_lower", np.broadcast_to(lower, (n,)) if np.ndim(lower) == 0 else lower, (n,))
        upper = _array("effort_upper", np.broadcast_to(upper, (n,)) if np.ndim(upper) == 0 else upper, (n,))
        if np.any(lower > upper):
            raise InvalidInputError("effort_bounds", [lower.tolist(), upper.tolist()], "lower > upper")
        object.__setattr__(self, "effort_lower", lower)
        object.__setattr__(self, "effort_upper", upper)

    @classmethod
    def from_hand(
        cls, force_lower: object, force_upper: object, jacobian: np.ndarray, gravity: np.ndarray, effort: np.ndarray
    ) -> Bounds:
        """``Bounds(force_lower, force_upper, jacobian, gravity, -effort, effort)``: a hand's
        bounds with symmetric effort limits [N m]. Inputs that need no check (finite float
        arrays of matching shapes, ``effort >= 0``, force bounds without NaN) are stored as
        they are (read-only, shared when they already are), the others go through the
        constructor: the same fields either way."""
        J, g, effort = np.asarray(jacobian), np.asarray(gravity), np.asarray(effort)
        try:
            box = [None if v is None else np.array(v, dtype=float) for v in (force_lower, force_upper)]
        except (TypeError, ValueError):
            return cls(force_lower, force_upper, jacobian, gravity, -effort, effort)
        if not (
            J.ndim == 2
            and g.shape == effort.shape == (J.shape[1],)
            and np.isfinite(J).all()
            and np.isfinite(g).all()
            and (effort >= 0).all()
            and not any(v is not None and np.isnan(v).any() for v in box)
        ):
            return cls(force_lower, force_upper, jacobian, gravity, -effort, effort)
        for v in box:
            if v is not None:
                v.setflags(write=False)
        fields = {"force_lower": box[0], "force_upper": box[1]}
        arrays = []
        for a in (J, g, -effort, effort):
            if not (a.dtype == float and not a.flags.writeable):
                a = np.array(a, dtype=float)
                a.setflags(write=False)
            arrays.append(a)
        bounds = object.__new__(cls)
        bounds.__dict__.update(
            fields, jacobian=arrays[0], gravity=arrays[1], effort_lower=arrays[2], effort_upper=arrays[3]
        )
        return bounds

    @property
    def has_effort(self) -> bool:
        return self.jacobian is not None

    @property
    def is_empty(self) -> bool:
        return self.force_lower is None and self.force_upper is None and self.jacobian is None

    def inequalities(self, m: int) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """The bounds as ``A x <= b`` with a label per row; infinite rows are dropped.

        Rows: ``x_upper[l]``, then ``x_lower[l]``, then per joint ``tau_upper[j]``, ``tau_lower[j]``.
        Built once per ``m`` (the bounds are immutable): ``A`` and ``b`` are read-only and shared,
        the labels a fresh list.
        """
        cache = self.__dict__.setdefault("_inequalities", {})
        cached = cache.get(m)
        if cached is None:
            A, b, labels = self._build_inequalities(m)
            A.setflags(write=False)
            b.setflags(write=False)
            cached = cache[m] = (A, b, tuple(labels))
        return cached[0], cached[1], list(cached[2])

    def _build_inequalities(self, m: int) -> tuple[np.ndarray, np.ndarray, list[str]]:
        blocks: list[np.ndarray] = []
        rhs: list[np.ndarray] = []
        labels: list[str] = []
        eye = np.eye(m)
        for value, sign, tag in ((self.force_upper, 1.0, "x_upper"), (self.force_lower, -1.0, "x_lower")):
            if value is None:
                continue
            v = np.full(m, value) if value.ndim == 0 else value  # (np.broadcast_to: 2 us)
            if v.shape != (m,):
                raise InvalidInputError(
                    tag.replace("x_", "force_"), value.tolist(), f"must be a scalar or {m} numbers"
                )
            finite = np.isfinite(v)
            if finite.all():  # the common case: every row kept, no fancy indexing
                blocks.append(sign * eye)
                rhs.append(sign * v)
                labels += _row_labels(tag, m)
                continue
            keep = np.flatnonzero(finite)
            blocks.append(sign * eye[keep])
            rhs.append(sign * v[keep])
            names = _row_labels(tag, m)
            labels += [names[l] for l in keep]
        if self.jacobian is not None:
            J = self.jacobian
            if J.shape[0] != m:
                raise InvalidInputError(
                    "jacobian", J.shape, f"must have {m} rows (one per contact wrench component)"
                )
            assert self.gravity is not None and self.effort_lower is not None and self.effort_upper is not None
            n = J.shape[1]
            # interleaved per joint: upper then lower, finite rows only
            A = np.empty((2 * n, m))
            A[0::2], A[1::2] = J.T, -J.T
            b = np.empty(2 * n)
            b[0::2] = self.effort_upper - self.gravity
            b[1::2] = self.gravity - self.effort_lower
            finite = np.empty(2 * n, dtype=bool)
            finite[0::2], finite[1::2] = np.isfinite(self.effort_upper), np.isfinite(self.effort_lower)
            if finite.all():
                blocks.append(A)
                rhs.append(b)
                labels += _row_labels("tau", n)
            else:
                keep = np.flatnonzero(finite)
                blocks.append(A[keep])
                rhs.append(b[keep])
                names = _row_labels("tau", n)
                labels += [names[k] for k in keep]
        if not labels:
            return np.zeros((0, m)), np.zeros(0), []
        return np.concatenate(blocks), np.concatenate(rhs), labels

    def joint_torques(self, x: np.ndarray) -> np.ndarray | None:
        """``tau = J^T x + g_ext`` [N m], or None without a Jacobian."""
        if self.jacobian is None:
            return None
        assert self.gravity is not None
        return self.jacobian.T @ x + self.gravity


@lru_cache(maxsize=64)
def _row_labels(tag: str, n: int) -> tuple[str, ...]:
    """Row names: ``x_upper[l]`` ... for the box; ``tau_upper[j]``, ``tau_lower[j]`` interleaved."""
    if tag == "tau":
        return tuple(f"tau_{side}[{j}]" for j in range(n) for side in ("upper", "lower"))
    return tuple(f"{tag}[{l}]" for l in range(n))


NO_BOUNDS = Bounds()


@dataclass(frozen=True, eq=False)
class _Problem:
    grasp: Grasp
    bounds: Bounds = field(default=NO_BOUNDS)

    @cached_property
    def inequalities(self) -> tuple[np.ndarray, np.ndarray, list[str]]:
        return self.bounds.inequalities(self.grasp.m)


@dataclass(frozen=True, eq=False)
class ForceClosureProblem(_Problem):
    """Force closure (Sec. 4.1): ``t* = max t`` s.t. ``G x = 0``, ``P(x) >= t I``, sum of normals 1.

    Bounds are ignored: force closure is a property of the contacts alone.
    """


@dataclass(frozen=True, eq=False)
class ExistenceProblem(_Problem):
    """Force existence (Sec. 4.2): is there ``x`` with ``G x = F``, ``P(x) >= 0`` and the bounds?

    Margin: ``t* = max t`` s.t. ``P(x) >= t I``, every bound slack ``>= t``, ``t <= 1``.
    """

    wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        object.__setattr__(self, "wrench", as_wrench(self.wrench))


@dataclass(frozen=True, eq=False)
class OptimizationProblem(_Problem):
    """Force optimization (Sec. 4.3): minimize ``w^T x - ln det P(x)`` s.t. ``G x = F``, bounds.

    weights: ``d_i >= 0`` per contact on its normal component (default 1);
    objective ``"linear"`` drops the barrier: ``min w^T x`` over the closed cones (an SOCP).
    """

    wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))
    weights: np.ndarray | None = None
    objective: Objective = "maxdet"

    def __post_init__(self) -> None:
        object.__setattr__(self, "wrench", as_wrench(self.wrench))
        k = self.grasp.k
        if self.weights is None:  # the default: 1 per contact, valid as it is
            d = np.ones(k)
            d.setflags(write=False)
            object.__setattr__(self, "weights", d)
            if self.objective not in ("maxdet", "linear"):
                raise InvalidInputError("objective", self.objective, "must be 'maxdet' or 'linear'")
            return
        d = _array("weights", self.weights)
        if d.ndim == 0:
            d = np.full(k, float(d))
        if d.shape != (k,):
            raise InvalidInputError("weights", self.weights, f"must be one number per contact ({k})")
        if not np.all(np.isfinite(d)) or np.any(d < 0):
            raise InvalidInputError("weights", self.weights, "must be finite and >= 0")
        d.setflags(write=False)
        object.__setattr__(self, "weights", d)
        if self.objective not in ("maxdet", "linear"):
            raise InvalidInputError("objective", self.objective, "must be 'maxdet' or 'linear'")

    @cached_property
    def weight_vector(self) -> np.ndarray:
        """``w`` in x-space: ``d_i`` on each normal component, 0 elsewhere."""
        w = np.zeros(self.grasp.m)
        assert self.weights is not None
        w[self.grasp.normal_index] = self.weights
        return w


@dataclass(frozen=True, eq=False)
class CapacityProblem(_Problem):
    """Wrench capacity: ``s* = max s`` s.t. ``G x = F0 + s d``, ``P(x) >= 0``, bounds."""

    direction: np.ndarray = field(default_factory=lambda: np.array([0, 0, 1.0, 0, 0, 0]))
    base_wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        d = as_wrench(self.direction, "direction")
        if not np.any(d):
            raise InvalidInputError("direction", d.tolist(), "must be non-zero")
        object.__setattr__(self, "direction", d)
        object.__setattr__(self, "base_wrench", as_wrench(self.base_wrench, "base_wrench"))


#: Names of the components of a contact wrench, in the order of ``x_i``.
COMPONENTS = ("t1", "t2", "normal", "torsion")


def describe_bound(label: str, joints: Sequence[str], grasp: Grasp, fingers: Sequence[str]) -> str:
    """A bound row's label (:meth:`Bounds.inequalities`) in words: ``tau_upper[3]`` ->
    ``joint_3.0 upper`` (``joints`` name the Jacobian's columns); ``x_lower[6]`` ->
    ``middle.normal lower`` (``fingers`` name the contacts)."""
    kind, _, rest = label.partition("[")
    index = int(rest.rstrip("]"))
    side = "upper" if kind.endswith("upper") else "lower"
    if kind.startswith("tau"):
        return f"{joints[index]} {side}"
    offsets = grasp.offsets
    i = int(np.searchsorted(offsets, index, side="right") - 1)
    return f"{fingers[i]}.{COMPONENTS[index - offsets[i]]} {side}"
