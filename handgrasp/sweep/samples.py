"""One sample's hand grasp document, parsed into what the kinematics and the problems need.

The base document is parsed once; per sample only the parts that a parameter changes are
parsed again (and cached by their values), the way
:func:`handgrasp.files.hand_document.spec_from_hand_document` parses them: the object with
:func:`~handgrasp.hand.objects.object_from_dict`, the contacts as
:class:`~handgrasp.hand.hand_grasp.FingerContact`, the posture with ``Hand.values`` and its limits,
gravity, wrenches, effort limits, force bounds, weights, contact tolerance.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.contacts import MODEL_DIMS, ContactLayout
from ..core.exceptions import InvalidInputError
from ..hand.hand_grasp import DEFAULT_CONTACT_TOLERANCE, FingerContact, as_finger_contact, parse_force_bounds
from ..hand.model import DEFAULT_GRAVITY, Hand
from ..hand.objects import GraspObject, Pose, object_from_dict
from .paths import SweepSpecError, assign
from .spec import SweepSpec

#: The parts of a hand grasp document, in the order they are parsed (later ones may use earlier ones).
_PARTS = (
    "object",
    "contacts",
    "posture",
    "gravity",
    "wrench",
    "external_wrench",
    "effort_limits",
    "force_bounds",
    "weights",
    "contact_tolerance",
)


@dataclass(frozen=True, eq=False)
class SampleSetup:
    """A sample's grasp inputs. posture: joint values in model order [rad]; gravity [m/s^2];
    wrench: the task wrench the fingers apply (``wrench - external_wrench`` + the object's
    weight), None when the document gives none; effort [N m] per joint; force_lower/upper:
    the contact-force box (None: none); weights: normal-force weights (None: 1)."""

    object: GraspObject
    contacts: tuple[FingerContact, ...]
    layout: ContactLayout
    posture: np.ndarray
    gravity: np.ndarray
    wrench: np.ndarray | None
    effort: np.ndarray
    force_lower: Any
    force_upper: Any
    weights: np.ndarray | None
    tolerance: float

    @property
    def task_wrench(self) -> np.ndarray:
        return np.zeros(6) if self.wrench is None else self.wrench


def _vector(where: str, value: Any, n: int, unit: str) -> np.ndarray:
    try:
        a = np.array(value, dtype=float).reshape(n)
    except (TypeError, ValueError) as err:
        raise InvalidInputError(where, value, f"must be {n} numbers {unit}") from err
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(where, value, "must be finite")
    return a


class SampleBuilder:
    """Parses sample documents of one sweep, reusing the parts no parameter changes."""

    def __init__(self, spec: SweepSpec, hand: Hand) -> None:
        self.spec = spec
        self.hand = hand
        self.base_dir = Path(spec.base_dir)
        self.fingers = spec.contact_fingers
        self._by_part: dict[str, list[int]] = {}
        for i, p in enumerate(spec.parameters):
            self._by_part.setdefault(p.top, []).append(i)
        self._cache: dict[Any, Any] = {}
        # parameters that only move the object (object.position, object.position[i])
        self._moves = [
            p.top == "object" and len(p.steps) >= 2 and p.steps[1].key == "position" for p in spec.parameters
        ]
        self.swept_joints = np.zeros(hand.n, dtype=bool)
        for p in spec.parameters:
            if p.top == "posture":
                if p.joint is not None and p.joint in hand.joint_names:
                    self.swept_joints[hand.joint_index(p.joint)] = True
                else:
                    self.swept_joints[:] = True

    def _doc_part(self, part: str, values: Sequence[Any]) -> Any:
        doc: Any = {part: self.spec.base.get(part)} if part in self.spec.base else {}
        for i in self._by_part.get(part, ()):
            doc = assign(doc, self.spec.parameters[i].steps, values[i])
        return doc.get(part)

    def _part(self, part: str, values: Sequence[Any], parse, *extra: Any) -> Any:
        indices = self._by_part.get(part, ())
        key: Any = (part, tuple(values[i] for i in indices), extra)
        try:
            hash(key)
        except TypeError:  # lists or mappings as values
            key = (part, json.dumps([values[i] for i in indices] + [_key(e) for e in extra], default=str))
        if key not in self._cache:
            if len(self._cache) > 4096:
                self._cache.clear()
            self._cache[key] = parse(self._doc_part(part, values), *extra)
        return self._cache[key]

    def build(self, values: Sequence[Any]) -> SampleSetup:
        """The sample with these parameter values; raises :class:`InvalidInputError`."""
        hand = self.hand
        obj = self._object(values)
        key = "contacts" if "contacts" in self.spec.base else "fingers"
        contacts, layout = self._part(key, values, self._contacts)
        posture = self._part("posture", values, self._posture)
        gravity = self._part("gravity", values, self._gravity)
        wrench = self._part("wrench", values, lambda d: None if d is None else _vector("wrench", d, 6, "[N, N m]"))
        external = self._part(
            "external_wrench",
            values,
            lambda d: None if d is None else _vector("external_wrench", d, 6, "[N, N m]"),
        )
        effort = self._part(
            "effort_limits",
            values,
            lambda d: hand.effort_limits if d is None else np.array(hand.with_limits(effort_limits=d).effort_limits),
        )
        m = sum(MODEL_DIMS[c.model] for c in contacts)
        lo, hi = self._part("force_bounds", values, parse_force_bounds, m)
        weights = self._part("weights", values, self._weights, len(contacts))
        tolerance = self._part("contact_tolerance", values, self._tolerance)
        F: np.ndarray | None = None
        if wrench is not None:
            F = wrench.copy()
        if external is not None:
            F = (np.zeros(6) if F is None else F) - external
        if obj.mass is not None:
            F = (np.zeros(6) if F is None else F) + obj.holding_wrench(gravity)
        return SampleSetup(obj, contacts, layout, posture, gravity, F, effort, lo, hi, weights, tolerance)

    def _object(self, values: Sequence[Any]) -> GraspObject:
        """The sample's object. A sweep of its position reuses the object parsed once for the
        other values (pose validation is most of the parsing) and only moves it."""
        indices = self._by_part.get("object", ())
        moving = [i for i in indices if self._moves[i]]
        if not moving:
            return self._part("object", values, lambda d: object_from_dict(d, self.base_dir))
        doc = self._doc_part("object", values)
        if not isinstance(doc, Mapping):
            return object_from_dict(doc, self.base_dir)
        rest = tuple(values[i] for i in indices if not self._moves[i])
        key: Any = ("object-template", rest)
        try:
            hash(key)
        except TypeError:
            key = ("object-template", json.dumps(list(rest), default=str))
        if key not in self._cache:
            self._cache[key] = object_from_dict(doc, self.base_dir)
        template = self._cache[key]
        position = _vector("object.position", doc.get("position", [0.0, 0.0, 0.0]), 3, "[m]")
        position.setflags(write=False)
        pose = object.__new__(Pose)
        pose.__dict__.update(position=position, rotation=template.pose.rotation)
        moved = copy.copy(template)
        moved.__dict__["pose"] = pose
        return moved

    def _contacts(self, doc: Any) -> tuple[tuple[FingerContact, ...], ContactLayout]:
        if not isinstance(doc, list) or not doc:
            raise InvalidInputError("contacts", doc, "must be a non-empty list of {finger, model, mu, mu_t}")
        out = tuple(as_finger_contact(item, f"contacts[{i}]") for i, item in enumerate(doc))
        for i, fc in enumerate(out):
            self.hand.fingertip(fc.finger, f"contacts[{i}].finger")
        names = tuple(self.hand.fingertip(fc.finger).finger for fc in out)
        if names != tuple(self.hand.fingertip(f).finger for f in self.fingers):
            raise InvalidInputError(
                "contacts", [fc.finger for fc in out], "the fingers in contact are fixed for a sweep"
            )
        if len(set(names)) != len(names):
            raise InvalidInputError("contacts", list(names), "a finger is listed twice")
        if any(fc.model != "pcwf" and fc.mu_t is None for fc in out):
            raise InvalidInputError("contacts", doc, "soft-finger models need mu_t")
        return out, ContactLayout([fc.model for fc in out])

    def _posture(self, doc: Any) -> np.ndarray:
        values = self.hand.values(doc, "posture")
        self.hand.check_limits(values, "posture")
        values.setflags(write=False)
        return values

    @staticmethod
    def _gravity(doc: Any) -> np.ndarray:
        g = _vector("gravity", DEFAULT_GRAVITY if doc is None else doc, 3, "[m/s^2]")
        g.setflags(write=False)
        return g

    @staticmethod
    def _weights(doc: Any, k: int) -> np.ndarray | None:
        if doc is None:
            return None
        try:
            w = np.array(doc, dtype=float)
        except (TypeError, ValueError) as err:
            raise InvalidInputError("weights", doc, "must be numbers, one per contact") from err
        if w.ndim == 0:
            w = np.full(k, float(w))
        if w.shape != (k,) or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise InvalidInputError("weights", doc, f"must be {k} finite numbers >= 0, one per contact")
        return w

    @staticmethod
    def _tolerance(doc: Any) -> float:
        if doc is None:
            return DEFAULT_CONTACT_TOLERANCE
        try:
            v = float(doc)
        except (TypeError, ValueError) as err:
            raise InvalidInputError("contact_tolerance", doc, "must be a number [m]") from err
        if not math.isfinite(v) or v <= 0:
            raise InvalidInputError("contact_tolerance", doc, "must be a finite number > 0 [m]")
        return v


def _key(value: Any) -> Any:
    return value if isinstance(value, (int, float, str)) else repr(value)


def validate(spec: SweepSpec, hand: Hand) -> None:
    """Check the base document, then every parameter value (grid points and choices; both
    ends of a continuous range) by parsing the base with that value put in. Raises
    :class:`~handgrasp.sweep.paths.SweepSpecError` naming the part at fault."""
    from dataclasses import replace

    try:
        SampleBuilder(replace(spec, parameters=(), _samples=[]), hand).build(())
    except InvalidInputError as err:
        raise SweepSpecError(f"base.{err.field}", err.value, err.reason) from err
    if spec.ik.fingers is not None:
        for i, f in enumerate(spec.ik.fingers):
            try:
                hand.fingertip(f, f"base.ik.fingers[{i}]")
            except InvalidInputError as err:
                raise SweepSpecError(err.field, err.value, err.reason) from err
    for p in spec.parameters:
        builder = SampleBuilder(replace(spec, parameters=(p,), _samples=[]), hand)
        for v in p.endpoints():
            try:
                builder.build((v,))
            except InvalidInputError as err:
                raise SweepSpecError(f"parameters.{p.path}", v, f"{err.field}: {err.reason}") from err
