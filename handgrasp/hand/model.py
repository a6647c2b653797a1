"""The hand: a URDF model in Pinocchio, its fingertips, limits, and postures.

A :class:`Hand` is built from a URDF file (plus the folders that ``package://`` URIs resolve
against) or from a known name (:data:`KNOWN_HANDS`). Its base frame is the URDF's root link,
which is Pinocchio's world frame: every position, normal, wrench and gravity vector handgrasp
reports for a hand is expressed in it.

Postures are given by joint name (a mapping) or as a vector in the model's joint order
(:attr:`Hand.joint_names`, Pinocchio's order, which need not be the URDF's). Nothing is
ever matched by position silently: a vector must have exactly one value per joint.

``hand.at(posture)`` returns a frozen :class:`HandPosture`: holding one means its kinematics
are up to date, and its configuration is a read-only copy (Pink's ``Configuration``
guarantee).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from importlib import metadata
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pinocchio as pin

from ..core.exceptions import InvalidInputError

#: Tolerance on joint limits when a posture is checked [rad or m].
LIMIT_TOLERANCE = 1e-6

#: Default gravity in the hand's base frame [m/s^2].
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)

#: URDF files shipped inside the package (package data), such as the three-finger test hand.
PACKAGE_URDF_DIR = Path(__file__).resolve().parent / "urdf"


# ---------------------------------------------------------------------------------------------
# Known hands


@dataclass(frozen=True)
class HandDescription:
    """A hand handgrasp knows by name: where its URDF is and which frames are fingertips.

    urdf: path relative to ``root`` (``"example-robot-data"``: the installed package's share
    folder; ``"handgrasp"``: the package's ``hand/urdf/`` folder; ``"generated"``: a URDF that
    handgrasp writes, :mod:`handgrasp.hand.trifinger`); fingertips: finger name -> tip
    frame; radius: fingertip radius [m] when the URDF gives none (None: read the URDF).
    """

    name: str
    root: str
    urdf: str
    fingertips: Mapping[str, str]
    radius: float | None = None
    note: str = ""


KNOWN_HANDS: Mapping[str, HandDescription] = MappingProxyType(
    {
        "allegro_right_hand": HandDescription(
            "allegro_right_hand",
            "example-robot-data",
            "robots/allegro_hand_description/urdf/allegro_right_hand.urdf",
            {
                "index": "link_3.0_tip",
                "middle": "link_7.0_tip",
                "ring": "link_11.0_tip",
                "thumb": "link_15.0_tip",
            },
            note="Wonik Allegro hand v4, right; fingertip radius 0.012 m read off the URDF's tip collision spheres.",
        ),
        "allegro_left_hand": HandDescription(
            "allegro_left_hand",
            "example-robot-data",
            "robots/allegro_hand_description/urdf/allegro_left_hand.urdf",
            {
                "index": "link_3.0_tip",
                "middle": "link_7.0_tip",
                "ring": "link_11.0_tip",
                "thumb": "link_15.0_tip",
            },
            note="Wonik Allegro hand v4, left; fingertip radius 0.012 m read off the URDF's tip collision spheres.",
        ),
        "trifinger": HandDescription(
            "trifinger",
            "generated",
            "trifinger",
            {"finger0": "finger0_tip_link", "finger120": "finger120_tip_link", "finger240": "finger240_tip_link"},
            note="TriFinger: three finger_edu fingers 120 degrees apart (handgrasp.hand.trifinger); effort limits "
            "0.36 N m (the motors'), fingertip radius 9.5 mm read off the lower link's mesh.",
        ),
        "three_finger_hand": HandDescription(
            "three_finger_hand",
            "handgrasp",
            "three_finger_hand.urdf",
            {"f0": "f0_tip", "f1": "f1_tip", "f2": "f2_tip"},
            note="handgrasp's own planar three-finger test hand (shipped in handgrasp/hand/urdf/).",
        ),
    }
)


def example_robot_data_dir() -> Path:
    """The installed example-robot-data share folder (``.../share/example-robot-data``).

    Its ``package://example-robot-data/...`` URIs resolve against its parent folder.
    """
    try:
        files = metadata.distribution("example-robot-data").files or []
    except metadata.PackageNotFoundError as err:
        raise InvalidInputError(
            "hand", "example-robot-data", "the package is not installed: pip install example-robot-data"
        ) from err
    for f in files:
        parts = Path(str(f)).parts
        if parts[-2:] == ("example-robot-data", "package.xml"):
            return Path(str(f.locate())).resolve().parent
    raise InvalidInputError(
        "hand", "example-robot-data", "installed, but its share/example-robot-data folder was not found"
    )


def known_hand_paths(name: str) -> tuple[Path, tuple[Path, ...]]:
    """URDF path and package folders of a known hand."""
    if name not in KNOWN_HANDS:
        raise InvalidInputError("hand", name, f"unknown hand; known hands: {', '.join(KNOWN_HANDS)}")
    d = KNOWN_HANDS[name]
    if d.root == "example-robot-data":
        share = example_robot_data_dir()
        return share / d.urdf, (share.parent,)
    if d.root == "generated":
        from .trifinger import trifinger_urdf

        return trifinger_urdf(), (example_robot_data_dir().parent,)
    return PACKAGE_URDF_DIR / d.urdf, (PACKAGE_URDF_DIR,)


# ---------------------------------------------------------------------------------------------
# Fingertips


@dataclass(frozen=True)
class Fingertip:
    """A fingertip: a sphere rigidly attached to a frame of the hand.

    finger: the finger's name; frame: Pinocchio frame the sphere moves with;
    radius: sphere radius [m]; center: the sphere's centre in that frame [m].
    """

    finger: str
    frame: str
    radius: float
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        r = float(self.radius)
        if not math.isfinite(r) or r < 0.0:
            raise InvalidInputError(f"fingertips.{self.finger}.radius", self.radius, "must be a finite number >= 0")
        try:
            c = tuple(float(v) for v in np.asarray(self.center, dtype=float).reshape(3))
        except (TypeError, ValueError) as err:
            raise InvalidInputError(f"fingertips.{self.finger}.center", self.center, "must be 3 numbers [m]") from err
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "center", c)


# ---------------------------------------------------------------------------------------------
# URDF reading


def resolve_uri(uri: str, urdf_dir: Path, package_dirs: Sequence[Path]) -> str:
    """Map a URDF file name (``package://pkg/rest``, ``file://``, relative) to a local path."""
    if uri.startswith("package://"):
        rest = uri[len("package://") :]
        package, _, tail = rest.partition("/")
        for d in package_dirs:
            for candidate in (d / package / tail, d / tail if d.name == package else None):
                if candidate is not None and candidate.exists():
                    return str(candidate)
        return str(package_dirs[0] / package / tail) if package_dirs else uri
    if uri.startswith("file://"):
        return uri[len("file://") :]
    p = Path(uri)
    return str(p if p.is_absolute() else urdf_dir / p)


@dataclass(frozen=True)
class UrdfOutline:
    """What a hand needs from its URDF text besides Pinocchio's model, read without yourdfpy
    (whose import takes seconds): each link's first sphere collision geometry (radius [m],
    centre in the link frame [m]), the links in file order and the links that are a joint's
    parent."""

    links: tuple[str, ...]
    parents: frozenset[str]
    spheres: Mapping[str, tuple[float, np.ndarray]]

    def sphere(self, link: str) -> tuple[float, np.ndarray] | None:
        """``(radius, centre)`` of the link's first sphere collision geometry, or None."""
        found = self.spheres.get(link)
        return None if found is None else (found[0], found[1].copy())


def read_urdf_outline(path: Path, field_name: str) -> UrdfOutline:
    """The :class:`UrdfOutline` of a URDF file; errors name the file (missing, not XML)."""
    from lxml import etree

    if not path.is_file():
        raise InvalidInputError(field_name, str(path), "URDF file not found")
    try:
        root = etree.parse(str(path), etree.XMLParser(remove_blank_text=True)).getroot()
    except etree.XMLSyntaxError as err:
        raise InvalidInputError(field_name, str(path), f"URDF is not valid XML: {err}") from err
    links, spheres = [], {}
    for link in root.iterfind("link"):
        name = link.get("name")
        links.append(name)
        for col in link.iterfind("collision"):
            sphere = col.find("geometry/sphere")
            if sphere is None:
                continue
            origin = col.find("origin")
            xyz = origin.get("xyz", "0 0 0") if origin is not None else "0 0 0"
            try:
                radius, center = float(sphere.get("radius")), np.array(xyz.split(), dtype=float).reshape(3)
            except (TypeError, ValueError) as err:
                raise InvalidInputError(field_name, str(path), f"link {name!r}: a sphere needs a radius and an xyz") from err
            spheres[name] = (radius, center)
            break
    parents = frozenset(p.get("link") for p in root.iterfind("joint/parent"))
    return UrdfOutline(tuple(links), parents, MappingProxyType(spheres))


def read_urdf(path: Path, package_dirs: Sequence[Path], field_name: str) -> Any:
    """Parse and validate a URDF with yourdfpy (no meshes loaded); errors name the file. Check
    the file first with :func:`read_urdf_outline` (missing, not XML)."""
    import yourdfpy

    try:
        urdf = yourdfpy.URDF.load(
            str(path),
            build_scene_graph=False,
            load_meshes=False,
            filename_handler=lambda fname: resolve_uri(fname, path.parent, package_dirs),
        )
    except Exception as err:  # yourdfpy raises KeyError/TypeError/... on malformed robots
        raise InvalidInputError(field_name, str(path), f"URDF does not parse: {type(err).__name__}: {err}") from err
    if not urdf.validate():
        errors = "; ".join(str(e) for e in urdf._errors) or "invalid"
        raise InvalidInputError(field_name, str(path), f"URDF is not valid: {errors}")
    return urdf


# ---------------------------------------------------------------------------------------------
# The hand


def joint_values(
    name: str,
    value: object,
    joint_names: Sequence[str],
    *,
    allow_scalar: bool = False,
    require_all: bool = True,
) -> np.ndarray:
    """One number per joint from a mapping by joint name, a vector in model order, or a scalar."""
    n = len(joint_names)
    if isinstance(value, Mapping):
        unknown = [k for k in value if k not in joint_names]
        if unknown:
            raise InvalidInputError(
                f"{name}.{unknown[0]}",
                value[unknown[0]],
                f"unknown joint {unknown[0]!r}; joints of this model: {', '.join(joint_names)}",
            )
        missing = [j for j in joint_names if j not in value]
        if missing and require_all:
            raise InvalidInputError(name, dict(value), f"missing joints: {', '.join(missing)}")
        out = np.full(n, np.nan)
        for i, j in enumerate(joint_names):
            if j in value:
                try:
                    out[i] = float(value[j])
                except (TypeError, ValueError) as err:
                    raise InvalidInputError(f"{name}.{j}", value[j], "must be a number") from err
                if not math.isfinite(out[i]):
                    raise InvalidInputError(f"{name}.{j}", value[j], "must be finite")
        return out
    if allow_scalar and isinstance(value, (int, float)) and not isinstance(value, bool):
        return np.full(n, float(value))
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        kinds = "a mapping joint name -> value" + (", a number" if allow_scalar else "")
        raise InvalidInputError(name, value, f"must be {kinds} or a list of {n} numbers in model order")
    try:
        out = np.array(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidInputError(name, value, "must be numbers") from err
    if out.shape != (n,):
        raise InvalidInputError(
            name,
            value,
            f"a list must have one value per joint in model order ({n}: {', '.join(joint_names)}), "
            f"got {out.size}; give a mapping joint name -> value to avoid order mistakes",
        )
    bad = np.flatnonzero(~np.isfinite(out))
    if bad.size:
        raise InvalidInputError(f"{name}.{joint_names[bad[0]]}", float(out[bad[0]]), "must be finite")
    return out


def override_efforts(effort: np.ndarray, value: object, joint_names: Sequence[str]) -> np.ndarray:
    """``effort`` with the limits in ``value`` (number, mapping by joint name, vector) replaced."""
    out = np.array(effort, dtype=float)
    given = joint_values("effort_limits", value, joint_names, allow_scalar=True, require_all=False)
    for i, v in enumerate(given):
        if np.isnan(v):
            continue
        if v < 0.0:
            raise InvalidInputError(f"effort_limits.{joint_names[i]}", float(v), "must be >= 0 [N m]")
        out[i] = v
    return out


class Hand:
    """A multi-fingered hand: Pinocchio model, fingertips, joint limits.

    urdf: URDF file; package_dirs: folders ``package://`` URIs resolve against;
    fingertips: finger name -> :class:`Fingertip`, a frame name, or ``{frame, radius, center}``
    (radius [m] read off the frame's link's sphere collision geometry when not given;
    None: every leaf link with a sphere collision geometry is a fingertip);
    effort_limits: overrides [N m] (a number, a mapping by joint name, or a vector in model
    order); position_limits: overrides, mapping joint name -> (lower, upper) [rad].

    Effort limits come from the URDF's ``<limit effort>``; a zero or missing value means no
    limit (inf). The model's gravity is left at Pinocchio's default; gravity for an analysis
    is given where it is used (:meth:`HandPosture.gravity_torques`).
    """

    def __init__(
        self,
        urdf: str | Path,
        package_dirs: Sequence[str | Path] = (),
        fingertips: Mapping[str, Fingertip | str | Mapping[str, Any]] | None = None,
        effort_limits: object = None,
        position_limits: Mapping[str, Sequence[float]] | None = None,
        name: str | None = None,
    ) -> None:
        path = Path(urdf).expanduser()
        self.urdf_path = path.resolve() if path.exists() else path
        self.package_dirs = tuple(Path(p).expanduser().resolve() for p in package_dirs)
        self.outline = read_urdf_outline(self.urdf_path, "hand.urdf")
        try:
            model = pin.buildModelFromUrdf(str(self.urdf_path))
        except (ValueError, RuntimeError) as err:
            # urdfdom prints its reason instead of raising it: yourdfpy's validation names it
            read_urdf(self.urdf_path, self.package_dirs, "hand.urdf")
            raise InvalidInputError("hand.urdf", str(self.urdf_path), f"Pinocchio cannot build it: {err}") from err
        self.model: pin.Model = model
        self.name = name or model.name
        self._check_joints()
        self.joint_names: tuple[str, ...] = tuple(model.names[1:])
        self._joint_index = {j: i for i, j in enumerate(self.joint_names)}
        self._set_limits(effort_limits, position_limits)
        self.fingertips: Mapping[str, Fingertip] = MappingProxyType(self._make_fingertips(fingertips))

    # -- construction helpers -----------------------------------------------------------------

    @classmethod
    def from_name(cls, name: str, **overrides: Any) -> Hand:
        """A known hand (:data:`KNOWN_HANDS`), e.g. ``Hand.from_name("allegro_right_hand")``."""
        path, package_dirs = known_hand_paths(name)
        d = KNOWN_HANDS[name]
        fingertips = overrides.pop("fingertips", None)
        if fingertips is None:
            fingertips = {
                finger: ({"frame": frame, "radius": d.radius} if d.radius is not None else frame)
                for finger, frame in d.fingertips.items()
            }
        return cls(path, package_dirs, fingertips=fingertips, name=name, **overrides)

    def _check_joints(self) -> None:
        for j in range(1, self.model.njoints):
            joint = self.model.joints[j]
            if joint.nv != 1 or joint.nq not in (1, 2):
                raise InvalidInputError(
                    "hand.urdf",
                    str(self.urdf_path),
                    f"joint {self.model.names[j]!r} ({joint.shortname()}) is not a 1-DoF joint; "
                    "only revolute, continuous and prismatic joints are supported",
                )

    def _set_limits(self, effort_limits: object, position_limits: Mapping[str, Sequence[float]] | None) -> None:
        model = self.model
        idx_v = [model.joints[j].idx_v for j in range(1, model.njoints)]
        idx_q = [model.joints[j].idx_q for j in range(1, model.njoints)]
        continuous = [model.joints[j].nq == 2 for j in range(1, model.njoints)]
        effort = np.array([model.effortLimit[i] for i in idx_v], dtype=float)
        effort[(effort <= 0.0) | (effort > 1e300)] = np.inf
        if effort_limits is not None:
            effort = override_efforts(effort, effort_limits, self.joint_names)
        lower = np.array([-np.inf if c else model.lowerPositionLimit[i] for i, c in zip(idx_q, continuous)])
        upper = np.array([np.inf if c else model.upperPositionLimit[i] for i, c in zip(idx_q, continuous)])
        lower[lower < -1e300] = -np.inf
        upper[upper > 1e300] = np.inf
        for joint, bounds in (position_limits or {}).items():
            if joint not in self._joint_index:
                raise InvalidInputError(
                    f"position_limits.{joint}", bounds, f"unknown joint; joints: {', '.join(self.joint_names)}"
                )
            try:
                lo, hi = (float(v) for v in bounds)
            except (TypeError, ValueError) as err:
                raise InvalidInputError(f"position_limits.{joint}", bounds, "must be [lower, upper]") from err
            if not lo <= hi:
                raise InvalidInputError(f"position_limits.{joint}", bounds, "lower > upper")
            lower[self._joint_index[joint]], upper[self._joint_index[joint]] = lo, hi
        for a in (effort, lower, upper):
            a.setflags(write=False)
        self.effort_limits: np.ndarray = effort
        self.lower_limits: np.ndarray = lower
        self.upper_limits: np.ndarray = upper

    def _make_fingertips(self, spec: Mapping[str, Fingertip | str | Mapping[str, Any]] | None) -> dict[str, Fingertip]:
        if spec is None:
            spec = self._detect_fingertips()
            if not spec:
                raise InvalidInputError(
                    "hand.fingertips",
                    None,
                    "no fingertips given and the URDF has no leaf link with a sphere collision geometry",
                )
        if not isinstance(spec, Mapping) or not spec:
            raise InvalidInputError("hand.fingertips", spec, "must be a non-empty mapping finger -> {frame, radius}")
        out: dict[str, Fingertip] = {}
        frame: Any
        radius: Any
        center: Any
        for finger, item in spec.items():
            where = f"hand.fingertips.{finger}"
            if isinstance(item, Fingertip):
                frame, radius, center = item.frame, item.radius, item.center
            elif isinstance(item, str):
                frame, radius, center = item, None, None
            elif isinstance(item, Mapping):
                unknown = set(item) - {"frame", "radius", "center"}
                if unknown:
                    raise InvalidInputError(
                        f"{where}.{sorted(unknown)[0]}", item, "unknown key; use frame, radius, center"
                    )
                if "frame" not in item:
                    raise InvalidInputError(f"{where}.frame", None, "is required")
                frame, radius, center = item["frame"], item.get("radius"), item.get("center")
            else:
                raise InvalidInputError(where, item, "must be a frame name or {frame, radius}")
            if not isinstance(frame, str) or not self.model.existFrame(frame):
                raise InvalidInputError(
                    f"{where}.frame", frame, f"unknown frame; frames of this hand: {', '.join(self.frame_names)}"
                )
            found = self.outline.sphere(frame)
            if radius is None:
                if found is None:
                    raise InvalidInputError(
                        f"{where}.radius",
                        None,
                        f"frame {frame!r} has no sphere collision geometry in the URDF; give the radius [m]",
                    )
                radius = found[0]
            if center is None:
                center = found[1] if found is not None else np.zeros(3)
            try:
                center_array = np.asarray(center, dtype=float).reshape(3)
                radius_value = float(radius)
            except (TypeError, ValueError) as err:
                raise InvalidInputError(where, item, "radius must be a number and center 3 numbers") from err
            out[str(finger)] = Fingertip(str(finger), frame, radius_value, tuple(center_array))
        return out

    def _detect_fingertips(self) -> dict[str, str]:
        outline = self.outline
        return {
            link: link
            for link in outline.links
            if link not in outline.parents and link in outline.spheres and self.model.existFrame(link)
        }

    # -- derived ------------------------------------------------------------------------------

    def __repr__(self) -> str:
        return f"Hand({self.name!r}, {len(self.joint_names)} joints, fingers {list(self.fingertips)})"

    @property
    def n(self) -> int:
        """Number of joints (Jacobian columns)."""
        return len(self.joint_names)

    @cached_property
    def frame_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.model.frames)

    @property
    def fingers(self) -> tuple[str, ...]:
        return tuple(self.fingertips)

    @cached_property
    def urdf(self) -> Any:
        """The yourdfpy model (no meshes loaded; read on first use); :meth:`trimesh_scene` loads them."""
        return read_urdf(self.urdf_path, self.package_dirs, "hand.urdf")

    def fingertip(self, finger: str, field_name: str = "finger") -> Fingertip:
        """The fingertip called ``finger`` (a finger name or its tip frame's name)."""
        if finger in self.fingertips:
            return self.fingertips[finger]
        for tip in self.fingertips.values():
            if tip.frame == finger:
                return tip
        raise InvalidInputError(
            field_name, finger, f"unknown finger; fingers of this hand: {', '.join(self.fingertips)}"
        )

    def joint_index(self, joint: str, field_name: str = "joint") -> int:
        try:
            return self._joint_index[joint]
        except KeyError:
            raise InvalidInputError(
                field_name, joint, f"unknown joint; joints: {', '.join(self.joint_names)}"
            ) from None

    def finger_joints(self, finger: str) -> tuple[str, ...]:
        """The joints that move the fingertip of ``finger``, root to tip, in model order."""
        tip = self.fingertip(finger)
        joint_id = self.model.frames[self.model.getFrameId(tip.frame)].parentJoint
        return tuple(self.model.names[j] for j in self.model.supports[joint_id] if j > 0)

    def values(self, posture: object, field_name: str = "posture") -> np.ndarray:
        """One joint value per joint in model order [rad or m], from a mapping or a vector.

        A :class:`HandPosture` gives its own values.
        """
        if isinstance(posture, HandPosture):
            if posture.hand is not self:
                return self.values(posture.as_dict(), field_name)
            return posture.values.copy()
        return joint_values(field_name, posture, self.joint_names)

    def config(self, values: np.ndarray) -> np.ndarray:
        """Pinocchio's configuration ``q`` (nq) from one value per joint (continuous: cos, sin)."""
        q = np.zeros(self.model.nq)
        for j in range(1, self.model.njoints):
            joint, v = self.model.joints[j], values[j - 1]
            if joint.nq == 1:
                q[joint.idx_q] = v
            else:
                q[joint.idx_q : joint.idx_q + 2] = (math.cos(v), math.sin(v))
        return q

    def check_limits(self, values: np.ndarray, field_name: str = "posture", tol: float = LIMIT_TOLERANCE) -> None:
        """Raise :class:`InvalidInputError` naming the first joint outside its limits."""
        for i, joint in enumerate(self.joint_names):
            v, lo, hi = values[i], self.lower_limits[i], self.upper_limits[i]
            if v < lo - tol or v > hi + tol:
                raise InvalidInputError(f"{field_name}.{joint}", float(v), f"outside the joint limits [{lo:g}, {hi:g}]")

    def clip(self, values: np.ndarray) -> np.ndarray:
        """Joint values clipped into the position limits."""
        return np.clip(values, self.lower_limits, self.upper_limits)

    def at(self, posture: object, check_limits: bool = True, field_name: str = "posture") -> HandPosture:
        """The hand at ``posture`` (mapping by joint name, or a vector in model order).

        A posture outside the joint limits (by more than :data:`LIMIT_TOLERANCE`) is an error
        unless ``check_limits=False``.
        """
        values = self.values(posture, field_name)
        if check_limits:
            self.check_limits(values, field_name)
        return HandPosture._make(self, values)

    def neutral(self) -> HandPosture:
        """All joints at 0, clipped into the limits."""
        return self.at(self.clip(np.zeros(self.n)))

    def with_limits(
        self, effort_limits: object = None, position_limits: Mapping[str, Sequence[float]] | None = None
    ) -> Hand:
        """A copy with effort limits and/or position limits overridden (same model)."""
        other = object.__new__(Hand)
        other.__dict__.update({k: v for k, v in self.__dict__.items() if k != "frame_names"})
        if effort_limits is not None:
            effort = override_efforts(self.effort_limits, effort_limits, self.joint_names)
            effort.setflags(write=False)
            other.effort_limits = effort
        if position_limits:
            lower, upper = self.lower_limits.copy(), self.upper_limits.copy()
            for joint, (lo, hi) in position_limits.items():
                i = self.joint_index(joint, f"position_limits.{joint}")
                if not float(lo) <= float(hi):
                    raise InvalidInputError(f"position_limits.{joint}", (lo, hi), "lower > upper")
                lower[i], upper[i] = float(lo), float(hi)
            lower.setflags(write=False)
            upper.setflags(write=False)
            other.lower_limits, other.upper_limits = lower, upper
        return other

    def trimesh_scene(self, posture: object | None = None, collision: bool = False) -> Any:
        """A ``trimesh.Scene`` of the hand at ``posture`` (yourdfpy; loads the meshes)."""
        import yourdfpy

        urdf = yourdfpy.URDF(
            robot=self.urdf.robot,
            build_scene_graph=not collision,
            build_collision_scene_graph=collision,
            load_meshes=not collision,
            load_collision_meshes=collision,
            filename_handler=lambda fname: resolve_uri(fname, self.urdf_path.parent, self.package_dirs),
        )
        if posture is not None:
            values = self.values(posture)
            cfg = {j: float(values[self._joint_index[j]]) for j in urdf.actuated_joint_names if j in self._joint_index}
            urdf.update_cfg(cfg)
        return urdf.collision_scene if collision else urdf.scene


def load_hand(
    hand: str | Path,
    package_dirs: Sequence[str | Path] = (),
    fingertips: Mapping[str, Any] | None = None,
    **options: Any,
) -> Hand:
    """A known hand by name (:data:`KNOWN_HANDS`) or a hand from a URDF path."""
    if isinstance(hand, str) and hand in KNOWN_HANDS:
        if package_dirs:
            warnings.warn("package_dirs ignored for a known hand", stacklevel=2)
        return Hand.from_name(hand, fingertips=fingertips, **options)
    path = Path(hand)
    if not path.suffix and not path.exists():
        raise InvalidInputError(
            "hand", str(hand), f"unknown hand; known hands: {', '.join(KNOWN_HANDS)}, or a URDF path"
        )
    return Hand(path, package_dirs, fingertips=fingertips, **options)


# ---------------------------------------------------------------------------------------------
# The hand at a posture


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass(frozen=True, eq=False)
class HandPosture:
    """The hand at one posture, kinematics computed. Build it with :meth:`Hand.at`.

    values: one joint value per joint in model order (read-only) [rad or m];
    q: Pinocchio's configuration vector (read-only).
    """

    hand: Hand
    values: np.ndarray
    q: np.ndarray
    _data: Any = field(repr=False)

    @classmethod
    def _make(cls, hand: Hand, values: np.ndarray) -> HandPosture:
        values = np.array(values, dtype=float)
        q = hand.config(values)
        data = hand.model.createData()
        pin.forwardKinematics(hand.model, data, q)
        pin.updateFramePlacements(hand.model, data)
        pin.computeJointJacobians(hand.model, data, q)
        values.setflags(write=False)
        q.setflags(write=False)
        return cls(hand, values, q, data)

    def __repr__(self) -> str:
        return f"HandPosture({self.hand.name!r}, {np.array2string(self.values, precision=4)})"

    def as_dict(self) -> dict[str, float]:
        """Joint name -> value."""
        return {j: float(v) for j, v in zip(self.hand.joint_names, self.values)}

    def _frame_id(self, frame: str) -> int:
        if not self.hand.model.existFrame(frame):
            raise InvalidInputError("frame", frame, f"unknown frame; frames: {', '.join(self.hand.frame_names)}")
        return self.hand.model.getFrameId(frame)

    def placement(self, frame: str) -> pin.SE3:
        """``T_base_frame`` (a copy)."""
        return pin.SE3(self._data.oMf[self._frame_id(frame)])

    def joint_placement(self, joint_id: int) -> pin.SE3:
        return pin.SE3(self._data.oMi[joint_id])

    def fingertip_center(self, finger: str) -> np.ndarray:
        """Centre of the fingertip sphere in the base frame [m]."""
        tip = self.hand.fingertip(finger)
        return self.placement(tip.frame).act(np.asarray(tip.center))

    def frame_jacobian(self, frame: str) -> np.ndarray:
        """``6 x n`` Jacobian of the frame's origin, LOCAL_WORLD_ALIGNED (linear; angular)."""
        return pin.getFrameJacobian(
            self.hand.model, self._data, self._frame_id(frame), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ).copy()

    def point_jacobian(self, frame: str, point: np.ndarray) -> np.ndarray:
        """``6 x n`` Jacobian of ``point`` (base frame [m]) taken as fixed on the frame's link.

        Rows 0-2: the point's linear velocity, rows 3-5: the link's angular velocity, both in
        base-frame axes: ``v_p = v_o + w x (p - o)``.
        """
        J = self.frame_jacobian(frame)
        o = self._data.oMf[self._frame_id(frame)].translation
        J[:3] -= _skew(np.asarray(point, dtype=float) - o) @ J[3:]
        return J

    def gravity_torques(self, gravity: Sequence[float] | np.ndarray = DEFAULT_GRAVITY) -> np.ndarray:
        """``g(q)`` [N m]: joint torques that hold the hand still under ``gravity`` [m/s^2]
        (base frame); Pinocchio's ``computeGeneralizedGravity`` on a copy of the model.
        """
        g = np.asarray(gravity, dtype=float).reshape(3)
        model = pin.Model(self.hand.model)
        model.gravity = pin.Motion(g, np.zeros(3))
        return pin.computeGeneralizedGravity(model, model.createData(), self.q).copy()
