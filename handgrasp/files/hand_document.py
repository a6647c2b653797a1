"""Hand grasp documents: the YAML/JSON mapping that names a hand, a posture, an object and the
contacts, read into a :class:`~handgrasp.core.spec.GraspSpec` through the hand layer.

The data flows one way: document -> :func:`hand_from_document` and
:func:`~handgrasp.hand.objects.object_from_dict` -> contact IK (optional) ->
:func:`~handgrasp.hand.hand_grasp.grasp_at_posture` -> ``GraspSpec``. Every key is described in
``docs/hand_documents.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..core.exceptions import InvalidInputError
from ..core.spec import GraspSpec
from ..core.validate import is_number, require_numbers
from ..hand.contact_ik import RECOMMENDED_COLLISION_MARGIN, solve_contact_ik
from ..hand.hand_grasp import DEFAULT_CONTACT_TOLERANCE, HandGrasp, as_finger_contact, grasp_at_posture
from ..hand.model import DEFAULT_GRAVITY, KNOWN_HANDS, Hand, load_hand
from ..hand.objects import object_from_dict

#: Keys of a hand grasp document (``handgrasp.hand.hand_grasp``; the sweep specs vary its fields).
HAND_DOCUMENT_KEYS = (
    "hand",
    "posture",
    "object",
    "contacts",
    "fingers",
    "ik",
    "wrench",
    "external_wrench",
    "gravity",
    "effort_limits",
    "force_bounds",
    "weights",
    "contact_tolerance",
    "name",
    "description",
)


_DOC_KEYS = set(HAND_DOCUMENT_KEYS)


def hand_from_document(value: object, base_dir: Path) -> Hand:
    if isinstance(value, str):
        if value in KNOWN_HANDS:
            return load_hand(value)
        path = Path(value).expanduser()
        if path.suffix.lower() != ".urdf":
            raise InvalidInputError(
                "hand", value, f"unknown hand; known hands: {', '.join(KNOWN_HANDS)}, or a .urdf path"
            )
        return Hand(path if path.is_absolute() else base_dir / path, (base_dir,))
    if not isinstance(value, Mapping):
        raise InvalidInputError("hand", value, "must be a known hand name or {urdf, package_dirs, fingertips}")
    unknown = set(value) - {"name", "urdf", "package_dirs", "fingertips", "position_limits"}
    if unknown:
        key = sorted(unknown)[0]
        raise InvalidInputError(
            f"hand.{key}", value[key], "unknown key; use name, urdf, package_dirs, fingertips, position_limits"
        )
    fingertips = value.get("fingertips")
    if fingertips is not None and not isinstance(fingertips, Mapping):
        raise InvalidInputError("hand.fingertips", fingertips, "must be a mapping finger -> {frame, radius}")
    position_limits = value.get("position_limits")
    if position_limits is not None and not isinstance(position_limits, Mapping):
        raise InvalidInputError("hand.position_limits", position_limits, "must be a mapping joint -> [lower, upper]")
    if "urdf" in value:
        if "name" in value and value["name"] in KNOWN_HANDS:
            raise InvalidInputError("hand", dict(value), "give either a known name or a urdf, not both")
        path = Path(str(value["urdf"])).expanduser()
        path = path if path.is_absolute() else base_dir / path
        dirs = value.get("package_dirs", [])
        if isinstance(dirs, str) or not isinstance(dirs, Sequence):
            raise InvalidInputError("hand.package_dirs", dirs, "must be a list of folders")
        package_dirs = [Path(str(d)).expanduser() for d in dirs]
        package_dirs = [d if d.is_absolute() else base_dir / d for d in package_dirs] or [base_dir]
        return Hand(path, package_dirs, fingertips=fingertips, position_limits=position_limits, name=value.get("name"))
    name = value.get("name")
    if name not in KNOWN_HANDS:
        raise InvalidInputError(
            "hand.name", name, f"unknown hand; known hands: {', '.join(KNOWN_HANDS)} (or give urdf)"
        )
    return Hand.from_name(str(name), fingertips=fingertips, position_limits=position_limits)


#: Keys of a document, and of its ``object``, whose values are numbers or lists / mappings of numbers.
_NUMERIC_KEYS = ("posture", "wrench", "external_wrench", "gravity", "effort_limits", "force_bounds", "weights")
_NUMERIC_OBJECT_KEYS = ("position", "orientation", "mass", "center_of_mass", "radius", "size", "height", "scale")


def _number(where: str, value: object, positive: bool = True) -> float:
    if not is_number(value):
        raise InvalidInputError(where, value, "must be a number")
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as err:
        raise InvalidInputError(where, value, "must be a number") from err
    if not math.isfinite(v) or (positive and v <= 0):
        raise InvalidInputError(where, value, "must be a finite number" + (" > 0" if positive else ""))
    return v


def spec_from_hand_document(doc: Mapping[str, Any], base_dir: Path) -> GraspSpec:
    """A :class:`GraspSpec` from a hand grasp document (the dict of a YAML/JSON file): the
    spec of :func:`hand_grasp_from_document`."""
    return hand_grasp_from_document(doc, base_dir).to_spec()


def hand_grasp_from_document(doc: Mapping[str, Any], base_dir: Path) -> HandGrasp:
    """The :class:`~handgrasp.hand.hand_grasp.HandGrasp` of a hand grasp document (the dict of a
    YAML/JSON file): the hand at its posture (after the contact IK, when asked), the object and
    the contacts, what the simulation (:mod:`handgrasp.sim`) and the spec are built from.

    Keys: ``hand`` (known name, a .urdf path, or ``{urdf, package_dirs, fingertips:
    {finger: {frame, radius}}, position_limits}``), ``posture`` (joint name -> value, or a
    list in model order), ``object`` (``{type, radius | size | height | file, position,
    orientation, mass, center_of_mass}``), ``contacts`` (or ``fingers``: list of ``{finger,
    model, mu, mu_t, t1}``), ``ik`` (true, or ``{fingers, tolerance, max_iterations, collision_margin}``; the
    other links keep ``collision_margin`` [m] from the object, default
    :data:`~handgrasp.hand.contact_ik.RECOMMENDED_COLLISION_MARGIN` (1 mm); null: unchecked),
    ``wrench`` (what the fingers apply, ``F = G x``), ``external_wrench`` (acting on the
    object), ``gravity`` (default ``[0, 0, -9.81]``), ``effort_limits`` [N m] overriding the
    URDF's (a number for every joint; a mapping joint -> number or ``[lower, upper]``; or a list in
    model order of numbers or pairs: :func:`~handgrasp.hand.hand_grasp.effort_bounds`),
    ``force_bounds`` (``[lower, upper]``), ``weights``, ``contact_tolerance`` [m].
    Relative paths are taken from ``base_dir``. Every bad input raises
    :class:`InvalidInputError` naming the field.
    """
    if not isinstance(doc, Mapping):
        raise InvalidInputError("document", type(doc).__name__, "a hand grasp document must be a mapping")
    base_dir = Path(base_dir)
    unknown = set(doc) - _DOC_KEYS
    if unknown:
        key = sorted(unknown)[0]
        raise InvalidInputError(
            key, doc[key], f"unknown key; keys of a hand grasp document: {', '.join(sorted(_DOC_KEYS))}"
        )
    for key in ("hand", "posture", "object"):
        if key not in doc:
            raise InvalidInputError(key, None, "is required in a hand grasp document")
    if "contacts" in doc and "fingers" in doc:
        raise InvalidInputError("fingers", doc["fingers"], "give contacts or fingers, not both")
    contacts_key = "contacts" if "contacts" in doc else "fingers"
    contact_items = doc.get(contacts_key)
    if not isinstance(contact_items, Sequence) or isinstance(contact_items, str) or not contact_items:
        raise InvalidInputError(contacts_key, contact_items, "must be a non-empty list of {finger, model, mu, mu_t}")

    for key in _NUMERIC_KEYS:
        if doc.get(key) is not None:
            require_numbers(key, doc[key])
    if isinstance(doc["object"], Mapping):
        for key in _NUMERIC_OBJECT_KEYS:
            if doc["object"].get(key) is not None:
                require_numbers(f"object.{key}", doc["object"][key])

    hand = hand_from_document(doc["hand"], base_dir)
    obj = object_from_dict(doc["object"], base_dir)
    finger_contacts = []
    for i, item in enumerate(contact_items):
        fc = as_finger_contact(item, f"{contacts_key}[{i}]")
        hand.fingertip(fc.finger, f"{contacts_key}[{i}].finger")
        finger_contacts.append(fc)
    posture = hand.at(doc["posture"])
    tolerance = _number("contact_tolerance", doc.get("contact_tolerance", DEFAULT_CONTACT_TOLERANCE))

    ik = doc.get("ik", False)
    if ik not in (False, None):
        options: dict[str, Any] = {"collision_margin": RECOMMENDED_COLLISION_MARGIN}
        if ik is True:
            fingers = [fc.finger for fc in finger_contacts]
        elif isinstance(ik, Mapping):
            unknown_ik = set(ik) - {"fingers", "tolerance", "max_iterations", "collision_margin"}
            if unknown_ik:
                key = sorted(unknown_ik)[0]
                raise InvalidInputError(
                    f"ik.{key}", ik[key], "unknown key; use fingers, tolerance, max_iterations, collision_margin"
                )
            fingers = list(ik.get("fingers", [fc.finger for fc in finger_contacts]))
            if "tolerance" in ik:
                options["tolerance"] = _number("ik.tolerance", ik["tolerance"])
            if "max_iterations" in ik:
                options["max_iterations"] = int(_number("ik.max_iterations", ik["max_iterations"]))
            if "collision_margin" in ik:  # null: the IK ignores the other links
                margin = ik["collision_margin"]
                options["collision_margin"] = None if margin is None else _number("ik.collision_margin", margin, False)
        else:
            keys = "fingers, tolerance, max_iterations, collision_margin"
            raise InvalidInputError("ik", ik, f"must be true, false or {{{keys}}}")
        result = solve_contact_ik(hand, posture, obj, fingers, **options)
        if not result.success:
            raise InvalidInputError("ik", ik, result.message())
        posture = result.posture

    return grasp_at_posture(
        posture,
        obj,
        finger_contacts,
        gravity=doc.get("gravity", DEFAULT_GRAVITY),
        wrench=doc.get("wrench"),
        external_wrench=doc.get("external_wrench"),
        effort_limits=doc.get("effort_limits"),
        force_bounds=doc.get("force_bounds"),
        weights=doc.get("weights"),
        tolerance=tolerance,
        field_name=contacts_key,
    )
