"""Sweep parameters: a path in the base document and its values (a list or a range), the
sampling (a grid of every combination, or random samples) and the samples it gives. The spec
format: :mod:`handgrasp.sweep.spec`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .paths import Step, SweepSpecError, resolve_path

_fail = SweepSpecError


# ---------------------------------------------------------------------------------------------
# Parameters and sampling


@dataclass(frozen=True, eq=False)
class Parameter:
    """One swept parameter: its path, and either a finite list of values or a range.

    values: the grid points / choices (None for a continuous range in random sampling);
    low, high, log: the continuous range; kind: ``float``, ``int``, ``bool``, ``str`` or
    ``json`` (other values: lists, mappings), which fixes the table column's type.
    """

    path: str
    steps: tuple[Step, ...]
    values: tuple[Any, ...] | None
    low: float | None = None
    high: float | None = None
    log: bool = False
    kind: str = "float"
    source: Any = None

    @property
    def top(self) -> str:
        assert self.steps[0].key is not None
        return self.steps[0].key

    @property
    def joint(self) -> str | None:
        """The joint name for ``posture.<joint>``, else None."""
        if self.top == "posture" and len(self.steps) == 2 and self.steps[1].key is not None:
            return self.steps[1].key
        return None

    def endpoints(self) -> list[Any]:
        if self.values is not None:
            return list(self.values)
        return [self.low, self.high]


def finite_number(where: str, value: Any) -> float:
    """``value`` as a float; a :class:`SweepSpecError` naming ``where`` unless a finite number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(where, value, "must be a number")
    v = float(value)
    if not math.isfinite(v):
        raise _fail(where, value, "must be finite")
    return v


def _kind(values: Sequence[Any]) -> str:
    if all(isinstance(v, bool) for v in values):
        return "bool"
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return "int"
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return "float"
    if all(isinstance(v, str) for v in values):
        return "str"
    return "json"


def _range_points(where: str, spec: Mapping[str, Any]) -> tuple[float, float, list[float] | None, bool]:
    unknown = set(spec) - {"from", "to", "num", "step", "log", "values"}
    if unknown:
        key = sorted(unknown)[0]
        raise _fail(f"{where}.{key}", spec[key], "unknown key; a range has from, to, num or step, log")
    if "values" in spec:
        if set(spec) != {"values"}:
            raise _fail(where, dict(spec), "give values, or a range {from, to, num | step}, not both")
        return 0.0, 0.0, None, False
    for key in ("from", "to"):
        if key not in spec:
            raise _fail(f"{where}.{key}", None, "is required for a range {from, to, num | step}")
    lo, hi = finite_number(f"{where}.from", spec["from"]), finite_number(f"{where}.to", spec["to"])
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise _fail(f"{where}.log", log, "must be true or false")
    if log and (lo <= 0 or hi <= 0):
        raise _fail(where, dict(spec), "a log range needs from > 0 and to > 0")
    if "num" in spec and "step" in spec:
        raise _fail(where, dict(spec), "give num or step, not both")
    points: list[float] | None = None
    if "num" in spec:
        num = spec["num"]
        if isinstance(num, bool) or not isinstance(num, int):
            raise _fail(f"{where}.num", num, "must be a whole number")
        if num < 1:
            raise _fail(f"{where}.num", num, "empty range: num must be >= 1")
        if num == 1:
            points = [lo]
        else:
            points = (np.geomspace(lo, hi, num) if log else np.linspace(lo, hi, num)).tolist()
    elif "step" in spec:
        if log:
            raise _fail(f"{where}.step", spec["step"], "a log range takes num, not step")
        step = finite_number(f"{where}.step", spec["step"])
        if step == 0 or (hi - lo) * step < 0:
            raise _fail(f"{where}.step", step, f"empty range: no step of {step:g} goes from {lo:g} to {hi:g}")
        count = int(math.floor((hi - lo) / step * (1 + 1e-12) + 1e-9)) + 1
        points = [lo + k * step for k in range(count)]
    elif lo == hi:
        points = [lo]
    if points is not None:  # 0.07500000000000001 -> 0.075: to 12 significant digits, for readable tables
        points = [float(f"{v:.12g}") for v in points]
    return lo, hi, points, log


def parse_parameter(path: str, spec: Any, base: Mapping[str, Any], random: bool, kind: str = "hand") -> Parameter:
    """One parameter of a sweep over ``base`` (a ``hand`` grasp or a ``stance`` document)."""
    where = f"parameters.{path}"
    steps = resolve_path(base, path, kind)
    if isinstance(spec, Mapping) and "values" in spec and set(spec) == {"values"}:
        spec = spec["values"]
    if isinstance(spec, list):
        if not spec:
            raise _fail(where, spec, "empty list of values")
        return Parameter(path, steps, tuple(spec), kind=_kind(spec), source=spec)
    if isinstance(spec, Mapping):
        lo, hi, points, log = _range_points(where, spec)
        if points is not None:
            return Parameter(path, steps, tuple(points), lo, hi, log, "float", dict(spec))
        if not random:
            raise _fail(where, dict(spec), "a grid needs num or step in a range {from, to, num | step}")
        return Parameter(path, steps, None, lo, hi, log, "float", dict(spec))
    raise _fail(where, spec, "must be a list of values or a range {from, to, num | step}")


@dataclass(frozen=True)
class Sampling:
    """``grid`` or ``random`` (``samples``, ``seed``)."""

    mode: str = "grid"
    samples: int = 0
    seed: int = 0

    def to_json(self) -> Any:
        return "grid" if self.mode == "grid" else {"random": self.samples, "seed": self.seed}


def parse_sampling(value: Any) -> Sampling:
    if value is None or value == "grid":
        return Sampling()
    if isinstance(value, Mapping) and set(value) <= {"random", "seed"} and "random" in value:
        n, seed = value["random"], value.get("seed", 0)
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise _fail("sampling.random", n, "empty sample: the number of random samples must be a whole number >= 1")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise _fail("sampling.seed", seed, "must be a whole number >= 0")
        return Sampling("random", n, seed)
    raise _fail("sampling", value, "must be 'grid' or {random: N, seed: S}")


@dataclass(frozen=True, eq=False)
class Samples:
    """The samples of a sweep: one tuple of parameter values per sample, and their normalized
    coordinates (N, d) in [0, 1] used to find the nearest sample for a warm start."""

    values: list[tuple[Any, ...]]
    coords: np.ndarray

    def __len__(self) -> int:
        return len(self.values)


def make_samples(parameters: Sequence[Parameter], sampling: Sampling) -> Samples:
    d = len(parameters)
    if sampling.mode == "grid":
        sizes = [len(p.values or ()) for p in parameters]
        n = int(np.prod(sizes)) if sizes else 1
        index = np.indices(sizes).reshape(d, -1).T if d else np.zeros((1, 0), dtype=int)
        values = [tuple(p.values[k] for p, k in zip(parameters, row)) for row in index]  # type: ignore[index]
        scale = np.array([max(s - 1, 1) for s in sizes], dtype=float)
        coords = index / scale if d else np.zeros((n, 0))
        return Samples(values, np.asarray(coords, dtype=float))
    rng = np.random.Generator(np.random.PCG64(sampling.seed))
    n = sampling.samples
    columns: list[list[Any]] = []
    coords = np.zeros((n, d))
    for j, p in enumerate(parameters):
        if p.values is not None:
            k = rng.integers(0, len(p.values), size=n)
            columns.append([p.values[i] for i in k])
            coords[:, j] = k / max(len(p.values) - 1, 1)
        else:
            assert p.low is not None and p.high is not None
            u = rng.random(n)
            if p.log:
                v = np.exp(np.log(p.low) + u * (np.log(p.high) - np.log(p.low)))
            else:
                v = p.low + u * (p.high - p.low)
            columns.append(v.tolist())
            coords[:, j] = u
    values = [tuple(col[i] for col in columns) for i in range(n)]
    return Samples(values, coords)


