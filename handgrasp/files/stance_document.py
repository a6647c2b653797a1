"""Stance documents: the YAML/JSON mapping that names a robot, a posture, the surfaces and the
feet on them, read into a :class:`~handgrasp.robot.stance.Stance` through the robot layer.

The data flows one way: document -> :func:`robot_from_document` -> ``Robot.at`` ->
:func:`~handgrasp.robot.stance.stance_at_posture` -> ``Stance`` (-> ``GraspSpec``). Every key
is described in ``docs/stances.md``. A document is a stance when it has a ``robot`` key.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.exceptions import InvalidInputError
from ..core.validate import require_numbers
from ..hand.model import DEFAULT_GRAVITY
from ..hand.objects import pose_from_dict
from ..robot.model import KNOWN_ROBOTS, Robot, load_robot
from ..robot.stance import DEFAULT_STANCE_TOLERANCE, GROUND, Stance, Surface, stance_at_posture

#: Keys of a stance document (the sweep specs vary its fields).
STANCE_DOCUMENT_KEYS = (
    "robot",
    "posture",
    "base_pose",
    "base_shift",
    "surfaces",
    "contacts",
    "feet",
    "gravity",
    "payload",
    "push",
    "effort_limits",
    "weights",
    "contact_tolerance",
    "least_friction",
    "name",
    "description",
)

_ROBOT_KEYS = {"name", "urdf", "srdf", "package_dirs", "feet", "floating", "posture"}


def is_stance_document(doc: Mapping[str, Any]) -> bool:
    """True for a stance document (it names a ``robot``)."""
    return "robot" in doc


def _path(value: object, base_dir: Path) -> Path:
    p = Path(str(value)).expanduser()
    return p if p.is_absolute() else base_dir / p


def robot_from_document(value: object, base_dir: Path) -> Robot:
    """A known robot's name, a .urdf path, or ``{name, urdf, srdf, package_dirs, feet, posture}``
    (a :class:`~handgrasp.robot.model.Robot` is taken as it is)."""
    if isinstance(value, Robot):
        return value
    if isinstance(value, str):
        return load_robot(value, base_dir)
    if not isinstance(value, Mapping):
        raise InvalidInputError("robot", value, "must be a known robot name or {urdf, srdf, package_dirs, feet}")
    unknown = set(value) - _ROBOT_KEYS
    if unknown:
        key = sorted(unknown)[0]
        raise InvalidInputError(f"robot.{key}", value[key], f"unknown key; use {', '.join(sorted(_ROBOT_KEYS))}")
    feet = value.get("feet")
    if feet is not None and not isinstance(feet, Mapping):
        raise InvalidInputError("robot.feet", feet, "must be a mapping foot name -> link")
    if "urdf" not in value:
        name = value.get("name")
        if name not in KNOWN_ROBOTS:
            raise InvalidInputError(
                "robot.name", name, f"unknown robot; known robots: {', '.join(KNOWN_ROBOTS)} (or give urdf)"
            )
        options: dict[str, Any] = {}
        if feet is not None:
            options["feet"] = dict(feet)
        if "posture" in value:
            options["default_posture"] = value["posture"]
        return Robot.from_name(str(name), **options)
    dirs = value.get("package_dirs", [])
    if isinstance(dirs, str) or not isinstance(dirs, Sequence):
        raise InvalidInputError("robot.package_dirs", dirs, "must be a list of folders")
    urdf = _path(value["urdf"], base_dir)
    return Robot(
        urdf,
        [_path(d, base_dir) for d in dirs] or [urdf.parent],
        srdf=None if value.get("srdf") is None else _path(value["srdf"], base_dir),
        feet=feet,
        floating=bool(value.get("floating", True)),
        name=value.get("name"),
        default_posture=value.get("posture"),
    )


def _surfaces(value: object) -> list[Surface]:
    if value is None:
        return [GROUND]
    if not isinstance(value, Mapping) or not value:
        raise InvalidInputError("surfaces", value, "must be a mapping name -> {point, normal} or {height}")
    return [Surface.from_dict(str(name), item) for name, item in value.items()]


def _shifted(robot: Robot, posture: Any, shift: object, items: Sequence[Any], contacts_key: str) -> Any:
    """The posture with the base moved by ``shift`` [m] and the feet in contact held in place."""
    from ..hand.objects import Pose
    from ..robot.feet import foot_shape
    from ..robot.hold_feet import hold_feet
    from ..robot.stance import as_foot_contact

    require_numbers("base_shift", shift)
    try:
        d = np.array(shift, dtype=float).reshape(3)
    except (TypeError, ValueError) as err:
        raise InvalidInputError("base_shift", shift, "must be 3 numbers [m]") from err
    if not np.all(np.isfinite(d)):
        raise InvalidInputError("base_shift", shift, "must be finite")
    links, soles = [], []
    for i, item in enumerate(items):
        fc = as_foot_contact(item, f"{contacts_key}[{i}]")
        foot = robot.foot(fc.foot, f"{contacts_key}[{i}].foot")
        links.append(foot.link)
        if foot_shape(robot, foot.link, fc.radius, f"{contacts_key}[{i}]").kind == "sole":
            soles.append(foot.link)
    pose = posture.base_pose
    return hold_feet(posture, Pose(pose.position + d, pose.rotation), links, soles, field_name="base_shift").posture


def stance_from_document(doc: Mapping[str, Any], base_dir: Path) -> Stance:
    """A :class:`Stance` from a stance document (the dict of a YAML/JSON file).

    Keys: ``robot`` (known name, .urdf path, or ``{name | urdf, srdf, package_dirs, feet,
    posture}``), ``posture`` (SRDF state name; joint name -> value, with ``state`` for the
    joints not named; default: the robot's SRDF state), ``base_pose`` (``{position,
    orientation}``; default the state's), ``base_shift`` (3 numbers [m]: the base moved by
    that, the feet in contact held where they stand: :mod:`handgrasp.robot.hold_feet`),
    ``surfaces`` (name -> ``{point, normal}`` or ``{height}``; default ``ground``, ``z = 0``,
    normal ``+z``), ``contacts`` (or ``feet``: list of foot names or ``{foot, surface, model,
    mu, mu_t, radius}``), ``gravity``,
    ``payload`` (``{mass, link, point}``), ``push`` (``{force, direction, link, point}``),
    ``effort_limits``, ``weights``, ``contact_tolerance`` [m], ``least_friction`` (bool).
    """
    if not isinstance(doc, Mapping):
        raise InvalidInputError("document", type(doc).__name__, "a stance document must be a mapping")
    unknown = set(doc) - set(STANCE_DOCUMENT_KEYS)
    if unknown:
        key = sorted(unknown)[0]
        raise InvalidInputError(
            key, doc[key], f"unknown key; keys of a stance document: {', '.join(sorted(STANCE_DOCUMENT_KEYS))}"
        )
    if "contacts" in doc and "feet" in doc:
        raise InvalidInputError("feet", doc["feet"], "give contacts or feet, not both")
    contacts_key = "contacts" if "contacts" in doc else "feet"
    items = doc.get(contacts_key)
    if not isinstance(items, Sequence) or isinstance(items, str) or not items:
        raise InvalidInputError(contacts_key, items, "must be a non-empty list of feet or {foot, surface, model, mu}")
    for key in ("gravity", "effort_limits", "weights", "contact_tolerance"):
        if doc.get(key) is not None:
            require_numbers(key, doc[key])
    robot = robot_from_document(doc["robot"], Path(base_dir))
    base_pose = None
    if doc.get("base_pose") is not None:
        if not isinstance(doc["base_pose"], Mapping):
            raise InvalidInputError("base_pose", doc["base_pose"], "must be {position, orientation}")
        base_pose = pose_from_dict(doc["base_pose"], "base_pose")
    posture = robot.at(doc.get("posture"), base_pose)
    if doc.get("base_shift") is not None:
        posture = _shifted(robot, posture, doc["base_shift"], items, contacts_key)
    tolerance = float(doc.get("contact_tolerance", DEFAULT_STANCE_TOLERANCE))
    if not tolerance > 0:
        raise InvalidInputError("contact_tolerance", doc.get("contact_tolerance"), "must be > 0 [m]")
    return stance_at_posture(
        posture,
        items,
        surfaces=_surfaces(doc.get("surfaces")),
        gravity=doc.get("gravity", DEFAULT_GRAVITY),
        payload=doc.get("payload"),
        push=doc.get("push"),
        effort_limits=doc.get("effort_limits"),
        weights=doc.get("weights"),
        tolerance=tolerance,
        field_name=contacts_key,
    )


def load_stance_file(path: str | Path) -> tuple[Stance, dict[str, Any]]:
    """The stance of a stance file and its document."""
    from .grasp_file import read_document

    path = Path(path)
    document = read_document(path)
    if not is_stance_document(document):
        raise InvalidInputError("robot", None, f"{path} is not a stance document (it has no 'robot' key)")
    return stance_from_document(document, path.parent), document
