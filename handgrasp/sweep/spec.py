"""Sweep specs: a hand grasp document, the parameters to vary in it, and the analyses to run.

A sweep spec is a YAML (or JSON) file::

    name: allegro_spheres                  # optional; name and description do not affect results
    description: spheres of several radii at several places in the palm
    base: ../allegro_sphere.yaml           # a hand grasp document: a path (relative to this file) or inline
    parameters:                            # path in the base document -> values
      object.radius: [0.035, 0.04, 0.045]                  # a list of values
      object.position[0]: {from: 0.07, to: 0.09, num: 5}   # evenly spaced, both ends included
      object.position[2]: {from: 0.05, to: 0.07, step: 0.01}
      contacts[*].mu: {from: 0.2, to: 1.0, num: 3, log: true}  # geometric spacing
    sampling: grid                         # or {random: 500, seed: 1}
    contact_ik: {warm_start: true}         # how each sample is brought into contact
    analyses:
      force_closure: true
      optimization: {wrench: document, joint_torques: true}
      existence: {hold: document, shake: [0, 0, 5, 0, 0, 0]}
      capacity: {payload: {direction: payload, base: document, limiting: true}}
      min_friction: {lower: 0.05, upper: 2.0, tolerance: 0.002}
    chunk_size: 64

**base** is a hand grasp document (``handgrasp.files.hand_document.spec_from_hand_document``): ``hand``,
``posture``, ``object``, ``contacts``, ``ik``, ``wrench``, ``external_wrench``, ``gravity``,
``effort_limits``, ``force_bounds``, ``weights``, ``contact_tolerance``. Each sample is that
document with the parameter values put in.

**parameters** maps a *path* to its values. A path names one place in the base document:
keys joined by dots (``object.radius``; keys may contain dots themselves, as joint names do:
``posture.joint_1.0``), list items by index (``object.position[0]``, ``contacts[1].mu``) or all
items at once (``contacts[*].mu``, ``contacts[*].model``). The last key may be absent from the
base (``object.mass``, ``effort_limits``): it is added. The hand and the list of fingers in
contact are fixed for a sweep (``hand``, ``contacts[i].finger``, ``ik`` cannot be swept).
Values are a list (numbers, strings such as contact models, or whole sub-documents), or a
range ``{from, to, num}`` / ``{from, to, step}`` (``log: true`` for geometric spacing; range points
are rounded to 12 significant digits).

**sampling**: ``grid`` (default) is the Cartesian product, in the order the parameters are
listed, the last one varying fastest; ``{random: N, seed: S}`` draws N samples, each parameter
independently: a range without ``num``/``step`` uniformly in ``[from, to]`` (log-uniformly with
``log: true``), a list or a range with ``num``/``step`` by uniform choice. Samples are numbered
from 0 in that order; the table has one row per sample.

**contact_ik**: the base document's ``ik`` (``true`` or ``{fingers, tolerance,
max_iterations}``) says which fingers the contact IK moves; ``contact_ik`` adds
``warm_start`` (default true: start from the solved posture of the nearest sample already
done in the same chunk, in normalized parameter coordinates, else from the document's
posture; swept posture joints keep their sample's value) and ``retry`` (default true: when a
warm start fails, try again from the document's posture). ``contact_ik: false`` turns the IK
off: the fingertips must touch the object at the document's posture (within
``contact_tolerance``). Without ``ik`` in the base and without ``contact_ik``, no IK runs;
``contact_ik: true`` (or a mapping) with no ``ik`` in the base moves every finger in contact.

**analyses** (any subset):

- ``force_closure: true``: has force closure, margin ``t*``, rank.
- ``optimization: true | {wrench, joint_torques, objective}``: the optimal contact forces for
  ``wrench`` (``document``, the default: the document's task wrench, the object's weight
  included; or 6 numbers); normal forces per finger, the largest share of a joint's effort
  limit used and the joint; ``joint_torques: true`` adds each joint's torque and share.
- ``existence: {NAME: WRENCH, ...}``: can the fingers apply WRENCH (``document`` or 6 numbers)
  within the cones and bounds; when not, the bounds that block it (dual certificate).
- ``capacity: {NAME: {direction, base, limiting, factor}}``: the largest ``s`` such that
  ``base + s direction`` can be applied; ``direction: payload`` is ``(-g, 0)`` per kg at the
  object's reference point (capacity in kg); ``base``: ``document`` (default) or ``zero`` or 6
  numbers; ``limiting: true`` names the bounds that block the wrench ``factor`` (default 1.01)
  times the capacity, from the existence certificate.
- ``min_friction: true | {lower, upper, tolerance}``: the least friction coefficient (the same
  ``mu`` at every contact) with force closure, by bisection on the force-closure margin;
  ``upper`` when even ``upper`` does not give closure is reported as NaN.

**chunk_size** (default 64): samples are computed in chunks of consecutive samples; a chunk is
one batch for the solver and one warm-start chain for the IK, and one file of results. The
chunks are part of the spec: results depend on them, not on where or in which order they run.

Warm starts are fast (one or two IK iterations instead of five to ten) but continue the
posture from sample to sample: the hand has more joints than gap constraints, so the posture
the IK settles on, and all that depends on it (closure, capacity), can differ from what a cold
start from the document's posture gives (``analysis/allegro_sphere_study.py`` measures it). Use
``contact_ik: {warm_start: false}`` when each answer must depend on its sample alone.

In YAML, quote paths with ``[*]`` inside flow mappings (``{"contacts[*].mu": [0.3, 0.6]}``):
``*`` and ``[`` mean something there. Block mappings (one ``path: values`` per line) need no quotes.

**The table** (``DIR/results.parquet``, one row per sample, in sample order; column list in
:func:`handgrasp.sweep.runner.table_columns`): ``sample``; one column per parameter, named by its
path; ``status`` (``ok``, ``ik_failed``, ``not_in_contact``, ``invalid``, ``error``) and ``error``
(why, for the others); the IK: ``ik.success``, ``ik.iterations``, ``ik.start`` (the sample it
was warm-started from, -1: the document's posture), ``ik.max_gap``, ``ik.gap.<finger>`` [m],
``ik.time`` [s]; ``q.<joint>`` the final posture [rad]; ``kinematics.time`` [s]; per analysis
``<analysis>.answer``, ``.margin``, ``.status``, ``.time`` [s] and a few more (normal forces,
torque use, limiting bounds, rounds). Every column but the ``*.time`` ones is deterministic: the
same spec gives the same table, to the bit, on any engine.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.exceptions import GraspFileError
from .parameters import (
    Parameter,
    Samples,
    Sampling,
    finite_number,
    make_samples,
    parse_parameter,
    parse_sampling,
)
from .paths import DOCUMENT_KEYS, FIXED_KEYS, Step, SweepSpecError, assign, path_text, resolve_path

#: Keys of a sweep spec, and those it must have.
SPEC_KEYS = ("name", "description", "base", "parameters", "sampling", "contact_ik", "analyses", "chunk_size")
REQUIRED_KEYS = ("base", "analyses")
#: What a sweep spec needs, as the errors about a spec's top level say it.
SPEC_NEEDS = (
    "a sweep spec is a mapping with the keys base (a hand grasp document: a path or inline) and analyses "
    f"(e.g. {{force_closure: true}}); optional: {', '.join(k for k in SPEC_KEYS if k not in REQUIRED_KEYS)}"
)
ANALYSES = ("force_closure", "optimization", "existence", "capacity", "min_friction", "collisions")
DEFAULT_CHUNK_SIZE = 64
FORMAT_VERSION = 1

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")


#: Re-exported: the paths and parameters of a spec live in .paths and .parameters.
__all__ = [
    "ANALYSES",
    "DOCUMENT_KEYS",
    "FIXED_KEYS",
    "REQUIRED_KEYS",
    "SPEC_KEYS",
    "SPEC_NEEDS",
    "Analyses",
    "CapacitySpec",
    "IKSettings",
    "Parameter",
    "Samples",
    "Sampling",
    "Step",
    "SweepSpec",
    "SweepSpecError",
    "assign",
    "finite_number",
    "load_sweep_spec",
    "make_samples",
    "parse_analyses",
    "parse_ik",
    "parse_parameter",
    "parse_sampling",
    "parse_sweep_spec",
    "path_text",
    "resolve_path",
]

_fail = SweepSpecError


# ---------------------------------------------------------------------------------------------
# Analyses


@dataclass(frozen=True)
class CapacitySpec:
    direction: tuple[float, ...] | str  # 6 numbers or "payload"
    base: tuple[float, ...] | str  # 6 numbers, "document" or "zero"
    limiting: bool = False
    factor: float = 1.01


@dataclass(frozen=True)
class Analyses:
    """What to compute for every sample (see the module docstring)."""

    force_closure: bool = False
    optimization: bool = False
    optimization_wrench: tuple[float, ...] | str = "document"
    joint_torques: bool = False
    objective: str = "maxdet"
    existence: tuple[tuple[str, tuple[float, ...] | str], ...] = ()
    capacity: tuple[tuple[str, CapacitySpec], ...] = ()
    min_friction: bool = False
    friction_lower: float = 0.01
    friction_upper: float = 2.0
    friction_tolerance: float = 1e-3
    collisions: bool = False
    self_collision: bool = True

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if self.force_closure:
            out["force_closure"] = True
        if self.optimization:
            out["optimization"] = {
                "wrench": _wrench_json(self.optimization_wrench),
                "joint_torques": self.joint_torques,
                "objective": self.objective,
            }
        if self.existence:
            out["existence"] = {name: _wrench_json(w) for name, w in self.existence}
        if self.capacity:
            out["capacity"] = {
                name: {
                    "direction": _wrench_json(c.direction),
                    "base": _wrench_json(c.base),
                    "limiting": c.limiting,
                    "factor": c.factor,
                }
                for name, c in self.capacity
            }
        if self.min_friction:
            out["min_friction"] = {
                "lower": self.friction_lower,
                "upper": self.friction_upper,
                "tolerance": self.friction_tolerance,
            }
        if self.collisions:
            out["collisions"] = {"self": self.self_collision}
        return out


def _wrench_json(w: tuple[float, ...] | str) -> Any:
    return w if isinstance(w, str) else list(w)


def _wrench(where: str, value: Any, words: Sequence[str]) -> tuple[float, ...] | str:
    if isinstance(value, str):
        if value in words:
            return value
        raise _fail(where, value, f"must be 6 numbers or one of {', '.join(words)}")
    if not isinstance(value, (list, tuple)) or len(value) != 6:
        raise _fail(where, value, f"must be 6 numbers (force [N], moment [N m]) or one of {', '.join(words)}")
    return tuple(finite_number(f"{where}[{i}]", v) for i, v in enumerate(value))


def _flag(where: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise _fail(where, value, "must be true or false")
    return value


def _options(where: str, value: Any, keys: Sequence[str]) -> Mapping[str, Any]:
    if value is True:
        return {}
    if not isinstance(value, Mapping):
        raise _fail(where, value, f"must be true or a mapping with {', '.join(keys)}")
    unknown = set(value) - set(keys)
    if unknown:
        key = sorted(unknown)[0]
        raise _fail(f"{where}.{key}", value[key], f"unknown key; use {', '.join(keys)}")
    return value


def _named(where: str, value: Any) -> Mapping[str, Any]:
    if not isinstance(value, Mapping) or not value:
        raise _fail(where, value, "must be a non-empty mapping NAME -> ...")
    for name in value:
        if not isinstance(name, str) or not _NAME.match(name):
            raise _fail(f"{where}.{name}", name, "names are letters, digits, '_' and '-', starting with a letter")
    return value


def parse_analyses(value: Any) -> Analyses:
    if not isinstance(value, Mapping) or not value:
        raise _fail("analyses", value, f"must be a non-empty mapping; analyses: {', '.join(ANALYSES)}")
    unknown = set(value) - set(ANALYSES)
    if unknown:
        key = sorted(unknown)[0]
        raise _fail(f"analyses.{key}", value[key], f"unknown analysis; analyses: {', '.join(ANALYSES)}")
    kw: dict[str, Any] = {}
    if value.get("force_closure") is not None:
        kw["force_closure"] = _flag("analyses.force_closure", value["force_closure"])
    opt = value.get("optimization")
    if opt not in (None, False):
        o = _options("analyses.optimization", opt, ("wrench", "joint_torques", "objective"))
        kw["optimization"] = True
        kw["optimization_wrench"] = _wrench("analyses.optimization.wrench", o.get("wrench", "document"), ["document"])
        kw["joint_torques"] = _flag("analyses.optimization.joint_torques", o.get("joint_torques", False))
        objective = o.get("objective", "maxdet")
        if objective not in ("maxdet", "linear"):
            raise _fail("analyses.optimization.objective", objective, "must be maxdet or linear")
        kw["objective"] = objective
    if value.get("existence") is not None:
        named = _named("analyses.existence", value["existence"])
        kw["existence"] = tuple(
            (name, _wrench(f"analyses.existence.{name}", w, ["document"])) for name, w in named.items()
        )
    if value.get("capacity") is not None:
        named = _named("analyses.capacity", value["capacity"])
        caps = []
        for name, c in named.items():
            where = f"analyses.capacity.{name}"
            if not isinstance(c, Mapping) or "direction" not in c:
                raise _fail(where, c, "must be {direction: 6 numbers | payload, base, limiting, factor}")
            o = _options(where, c, ("direction", "base", "limiting", "factor"))
            direction = _wrench(f"{where}.direction", o["direction"], ["payload"])
            if not isinstance(direction, str) and not any(direction):
                raise _fail(f"{where}.direction", list(direction), "must be non-zero")
            factor = finite_number(f"{where}.factor", o.get("factor", 1.01))
            if factor <= 1.0:
                raise _fail(f"{where}.factor", factor, "must be > 1 (a wrench just above the capacity)")
            caps.append(
                (
                    name,
                    CapacitySpec(
                        direction,
                        _wrench(f"{where}.base", o.get("base", "document"), ["document", "zero"]),
                        _flag(f"{where}.limiting", o.get("limiting", False)),
                        factor,
                    ),
                )
            )
        kw["capacity"] = tuple(caps)
    mf = value.get("min_friction")
    if mf not in (None, False):
        o = _options("analyses.min_friction", mf, ("lower", "upper", "tolerance"))
        lo = finite_number("analyses.min_friction.lower", o.get("lower", 0.01))
        hi = finite_number("analyses.min_friction.upper", o.get("upper", 2.0))
        tol = finite_number("analyses.min_friction.tolerance", o.get("tolerance", 1e-3))
        if not 0 < lo < hi:
            raise _fail("analyses.min_friction", dict(o), "needs 0 < lower < upper")
        if tol <= 0:
            raise _fail("analyses.min_friction.tolerance", tol, "must be > 0")
        kw.update(min_friction=True, friction_lower=lo, friction_upper=hi, friction_tolerance=tol)
    col = value.get("collisions")
    if col not in (None, False):
        o = _options("analyses.collisions", col, ("self",)) if col is not True else {}
        kw.update(collisions=True, self_collision=_flag("analyses.collisions.self", o.get("self", True)))
    analyses = Analyses(**kw)
    if not (
        analyses.force_closure
        or analyses.optimization
        or analyses.existence
        or analyses.capacity
        or analyses.min_friction
        or analyses.collisions
    ):
        raise _fail("analyses", dict(value), "every analysis is turned off")
    return analyses


# ---------------------------------------------------------------------------------------------
# Contact IK settings


#: The sweeps' default ``base.ik.collision_margin`` [m]: the contact IK's
#: ``RECOMMENDED_COLLISION_MARGIN`` (not imported: the spec module stays free of Pinocchio).
DEFAULT_COLLISION_MARGIN = 1e-3


@dataclass(frozen=True)
class IKSettings:
    """Contact IK of a sweep: which fingers it moves (None: no IK), tolerance [m], iterations,
    collision_margin [m] (parsed specs default to 1 mm; None: the other links are not looked at)."""

    fingers: tuple[str, ...] | None
    tolerance: float = 1e-6
    max_iterations: int = 200
    warm_start: bool = True
    retry: bool = True
    collision_margin: float | None = None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "fingers": None if self.fingers is None else list(self.fingers),
            "tolerance": self.tolerance,
            "max_iterations": self.max_iterations,
            "warm_start": self.warm_start,
            "retry": self.retry,
        }
        if self.collision_margin is not None:  # absent when unset: older specs keep their hash
            out["collision_margin"] = self.collision_margin
        return out


def parse_ik(base: Mapping[str, Any], value: Any, contact_fingers: Sequence[str]) -> IKSettings:
    ik = base.get("ik", False)
    if value is False:
        return IKSettings(None)
    options = _options("contact_ik", value, ("warm_start", "retry")) if value not in (None, True) else {}
    warm = _flag("contact_ik.warm_start", options.get("warm_start", True))
    retry = _flag("contact_ik.retry", options.get("retry", True))
    if ik in (False, None) and value is None:
        return IKSettings(None)
    fingers: list[str] = list(contact_fingers)
    tol, iters, margin = 1e-6, 200, DEFAULT_COLLISION_MARGIN  # null in base.ik: no margin
    if isinstance(ik, Mapping):
        unknown = set(ik) - {"fingers", "tolerance", "max_iterations", "collision_margin"}
        if unknown:
            key = sorted(unknown)[0]
            raise _fail(
                f"base.ik.{key}", ik[key], "unknown key; use fingers, tolerance, max_iterations, collision_margin"
            )
        if "collision_margin" in ik:
            value = ik["collision_margin"]
            margin = None if value is None else finite_number("base.ik.collision_margin", value)
            if margin is not None and margin < 0:
                raise _fail("base.ik.collision_margin", margin, "must be >= 0 [m]")
        if "fingers" in ik:
            if not isinstance(ik["fingers"], list) or not ik["fingers"]:
                raise _fail("base.ik.fingers", ik["fingers"], "must be a non-empty list of fingers")
            fingers = [str(f) for f in ik["fingers"]]
        if "tolerance" in ik:
            tol = finite_number("base.ik.tolerance", ik["tolerance"])
            if tol <= 0:
                raise _fail("base.ik.tolerance", tol, "must be > 0 [m]")
        if "max_iterations" in ik:
            m = ik["max_iterations"]
            if isinstance(m, bool) or not isinstance(m, int) or m < 0:
                raise _fail("base.ik.max_iterations", m, "must be a whole number >= 0")
            iters = m
    elif ik not in (True, False, None):
        raise _fail("base.ik", ik, "must be true, false or {fingers, tolerance, max_iterations}")
    return IKSettings(tuple(fingers), tol, iters, warm, retry, margin)


# ---------------------------------------------------------------------------------------------
# The spec


@dataclass(frozen=True, eq=False)
class SweepSpec:
    """A parsed sweep spec (see the module docstring). ``base`` is the resolved hand grasp
    document, ``base_dir`` the folder its relative paths are taken from."""

    base: dict[str, Any]
    base_dir: str
    parameters: tuple[Parameter, ...]
    sampling: Sampling
    ik: IKSettings
    analyses: Analyses
    chunk_size: int = DEFAULT_CHUNK_SIZE
    name: str = ""
    description: str = ""
    source: str = ""
    _samples: list[Samples] = field(default_factory=list, repr=False)

    @property
    def contact_fingers(self) -> tuple[str, ...]:
        items = self.base.get("contacts", self.base.get("fingers", []))
        return tuple(str(c["finger"]) if isinstance(c, Mapping) else str(c) for c in items)

    @property
    def samples(self) -> Samples:
        if not self._samples:
            self._samples.append(make_samples(self.parameters, self.sampling))
        return self._samples[0]

    @property
    def n_samples(self) -> int:
        if self.sampling.mode == "random":
            return self.sampling.samples
        return int(np.prod([len(p.values or ()) for p in self.parameters])) if self.parameters else 1

    @property
    def n_chunks(self) -> int:
        return -(-self.n_samples // self.chunk_size)

    def chunk_range(self, chunk: int) -> range:
        return range(chunk * self.chunk_size, min((chunk + 1) * self.chunk_size, self.n_samples))

    def sample_document(self, values: Sequence[Any]) -> dict[str, Any]:
        """The hand grasp document of one sample."""
        doc: Any = self.base
        for p, v in zip(self.parameters, values):
            doc = assign(doc, p.steps, v)
        return doc

    def to_payload(self) -> dict[str, Any]:
        """Everything that fixes the results, JSON-ready (what workers receive and the hash covers)."""
        return {
            "format": FORMAT_VERSION,
            "base": self.base,
            "base_dir": self.base_dir,
            "parameters": {p.path: p.source for p in self.parameters},
            "sampling": self.sampling.to_json(),
            "contact_ik": self.ik.to_json(),
            "analyses": self.analyses.to_json(),
            "chunk_size": self.chunk_size,
        }

    @classmethod
    def from_payload(cls, payload: Mapping[str, Any]) -> SweepSpec:
        return _build(
            payload["base"],
            Path(payload["base_dir"]),
            payload["parameters"],
            payload["sampling"],
            None,
            payload["analyses"],
            payload["chunk_size"],
            ik_settings=payload["contact_ik"],
        )

    def spec_hash(self, extra: Mapping[str, Any] | None = None) -> str:
        """SHA-256 of what fixes the results: the payload (``base_dir`` left out, so a moved
        folder still resumes), the handgrasp version, and ``extra`` (e.g. the URDF's hash)."""
        from .. import __version__

        payload = dict(self.to_payload())
        payload.pop("base_dir")
        payload["handgrasp"] = __version__
        payload["extra"] = dict(extra or {})
        text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=_json_default)
        return hashlib.sha256(text.encode()).hexdigest()


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON: {type(value).__name__}")


def _build(
    base: Mapping[str, Any],
    base_dir: Path,
    parameters: Any,
    sampling: Any,
    contact_ik: Any,
    analyses: Any,
    chunk_size: Any,
    name: str = "",
    description: str = "",
    source: str = "",
    ik_settings: Mapping[str, Any] | None = None,
) -> SweepSpec:
    if not isinstance(base, Mapping):
        raise _fail("base", base, "must be a hand grasp document (a mapping) or the path of one")
    for key in ("hand", "posture", "object"):
        if key not in base:
            raise _fail(f"base.{key}", None, "is required in the base hand grasp document")
    unknown = set(base) - set(DOCUMENT_KEYS)
    if unknown:
        key = sorted(unknown)[0]
        raise _fail(f"base.{key}", base[key], f"unknown key; keys of a hand grasp document: {', '.join(DOCUMENT_KEYS)}")
    contacts = base.get("contacts", base.get("fingers"))
    if not isinstance(contacts, list) or not contacts:
        raise _fail("base.contacts", contacts, "must be a non-empty list of {finger, model, mu, mu_t}")
    for i, c in enumerate(contacts):
        if not (isinstance(c, str) or (isinstance(c, Mapping) and "finger" in c)):
            raise _fail(f"base.contacts[{i}]", c, "must be a finger name or {finger, model, mu, mu_t}")
    samp = parse_sampling(sampling)
    if parameters is None:
        parameters = {}
    if not isinstance(parameters, Mapping):
        raise _fail("parameters", parameters, "must be a mapping path -> values")
    params = tuple(parse_parameter(str(path), v, base, samp.mode == "random") for path, v in parameters.items())
    seen: dict[tuple[Step, ...], str] = {}
    for p in params:
        if p.steps in seen:
            raise _fail(f"parameters.{p.path}", p.path, f"names the same place as {seen[p.steps]!r}")
        seen[p.steps] = p.path
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise _fail("chunk_size", chunk_size, "must be a whole number >= 1")
    fingers = [str(c["finger"]) if isinstance(c, Mapping) else str(c) for c in contacts]
    if ik_settings is not None:
        ik = IKSettings(
            None if ik_settings["fingers"] is None else tuple(ik_settings["fingers"]),
            float(ik_settings["tolerance"]),
            int(ik_settings["max_iterations"]),
            bool(ik_settings["warm_start"]),
            bool(ik_settings["retry"]),
            ik_settings.get("collision_margin"),
        )
    else:
        ik = parse_ik(base, contact_ik, fingers)
    return SweepSpec(
        dict(base),
        str(base_dir),
        params,
        samp,
        ik,
        parse_analyses(analyses),
        chunk_size,
        name,
        description,
        source,
    )


def _read(path: Path, what: str | None) -> dict[str, Any]:
    """The mapping of a YAML/JSON file; errors name ``what`` (None: the file's own error)."""
    from ..files.grasp_file import read_document

    try:
        return read_document(path)
    except GraspFileError as err:
        if what is None:
            if _parses_to_non_mapping(path):  # empty, or a list: say what a sweep spec is
                raise _fail("spec", str(path), f"the file holds no mapping; {SPEC_NEEDS}") from None
            raise
        reason = str(err)
        if reason.startswith(f"{path}: "):
            reason = reason[len(f"{path}: ") :]
        raise _fail(what, str(path), reason) from None


def _parses_to_non_mapping(path: Path) -> bool:
    """Is the file valid YAML/JSON whose top level is not a mapping (or empty)?"""
    try:
        text = path.read_text(encoding="utf-8")
        if path.suffix.lower() in (".yaml", ".yml"):
            import yaml

            doc = yaml.safe_load(text)
        else:
            doc = json.loads(text) if text.strip() else None
    except Exception:  # noqa: BLE001 - unreadable or invalid: read_document's message says why
        return False
    return not isinstance(doc, Mapping)


def parse_sweep_spec(doc: Mapping[str, Any], base_dir: str | Path, source: str = "") -> SweepSpec:
    """A :class:`SweepSpec` from the mapping of a sweep spec file (relative paths from ``base_dir``)."""
    if not isinstance(doc, Mapping):
        raise _fail("spec", doc, f"must be a mapping; {SPEC_NEEDS}")
    unknown = set(doc) - set(SPEC_KEYS)
    if unknown:
        key = sorted(unknown)[0]
        raise _fail(key, doc[key], f"unknown key; keys of a sweep spec: {', '.join(SPEC_KEYS)}")
    missing = [key for key in REQUIRED_KEYS if key not in doc]
    if missing:
        raise _fail(missing[0], None, f"is required in a sweep spec (missing: {', '.join(missing)}); {SPEC_NEEDS}")
    base_dir = Path(base_dir).resolve()
    base = doc["base"]
    doc_dir = base_dir
    if isinstance(base, str):
        path = Path(base).expanduser()
        path = path if path.is_absolute() else base_dir / path
        base = _read(path, "base")
        doc_dir = path.resolve().parent
    return _build(
        base,
        doc_dir,
        doc.get("parameters"),
        doc.get("sampling"),
        doc.get("contact_ik"),
        doc["analyses"],
        doc.get("chunk_size", DEFAULT_CHUNK_SIZE),
        str(doc.get("name", "")),
        str(doc.get("description", "")),
        source,
    )


def load_sweep_spec(path: str | Path, chunk_size: int | None = None) -> SweepSpec:
    """Read a sweep spec file; ``chunk_size`` overrides the file's."""
    path = Path(path)
    doc = _read(path, None)
    if chunk_size is not None:
        doc = dict(doc)
        doc["chunk_size"] = chunk_size
    return parse_sweep_spec(doc, path.parent, str(path))
