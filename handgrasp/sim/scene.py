"""The MuJoCo scene of a hand grasp: the hand's URDF, the object as a free body, the contacts.

What the scene holds, built from the same URDF and the same document as the analysis:

- the hand (:func:`urdf_spec`): MuJoCo's URDF compiler, fixed links kept as bodies
  (``fusestatic`` off, so that the fingertip links exist), visual meshes dropped, the links'
  inertias from the URDF's ``<inertial>`` alone (as Pinocchio), the root link fixed to the world;
- collision primitives only: one sphere per fingertip of the hand (radius and centre as
  handgrasp's :class:`~handgrasp.hand.model.Fingertip`), and, with ``links=True``, the URDF's
  primitive collision shapes (boxes, cylinders, spheres, capsules) of every other link; meshes
  never. The hand does not collide with itself (handgrasp's statics do not model it);
- the object (:func:`add_object`) as a free body with the document's mass, its centre of mass,
  and the inertia of a uniform solid of its shape;
- one explicit contact pair per grasp contact (:mod:`handgrasp.sim.contact_model`: condim and
  friction of the contact's model, ``mu``, ``mu_t``), elliptic cones, ``impratio``; every other
  hand-object contact (an unmodeled one) takes the least ``mu`` of the grasp, condim 3;
- one torque motor per joint (:func:`add_motors`): force ``tau_cmd + K (q0 - q)`` clipped to the
  effort limits (``K = 0`` by default: pure torque control), the joints' viscous damping; the
  URDF's joint friction is left out (the statics have none).

A floating-base robot (a stance) would reuse :func:`urdf_spec` with a free root and ground
geoms in place of :func:`add_object`; the contact pairs and motors are built the same way.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.exceptions import InvalidInputError, SimulationError
from ..hand.hand_grasp import HandGrasp
from ..hand.objects import Box, Cylinder, GraspObject, MeshObject, Sphere
from .contact_model import contact_parameters

try:
    import mujoco
except ModuleNotFoundError as err:  # pragma: no cover - exercised only without the extra
    raise ModuleNotFoundError(
        "handgrasp.sim needs MuJoCo: pip install 'handgrasp[sim]' (mujoco>=3.2)", name="mujoco"
    ) from err

#: Simulation time step [s] and MuJoCo's ratio of frictional to normal impedance: with them
#: grasp contacts inside their cones do not creep.
DEFAULT_TIMESTEP = 5e-4
DEFAULT_IMPRATIO = 10.0
#: Viscous joint damping [N m s/rad] when none is given (the URDF's ``<dynamics>`` values of the
#: Allegro hand, 3-10 N m s/rad with 5-12 N m of friction, are placeholders, not the motors').
DEFAULT_DAMPING = 0.05
#: Iterations of MuJoCo's no-slip solver, which removes the creep of soft contacts inside their
#: cones (without it an object held well inside its cones slides a fraction of a mm per second).
DEFAULT_NOSLIP_ITERATIONS = 20

#: Collision bits: hand geoms collide with the object, never with each other.
_HAND_BITS = (2, 1)  # contype, conaffinity
_OBJECT_BITS = (1, 2)
OBJECT_BODY = "handgrasp_object"
OBJECT_GEOM = "handgrasp_object"


def _tip_geom(finger: str) -> str:
    return f"handgrasp_tip_{finger}"


@dataclass(frozen=True)
class SceneOptions:
    """How the scene is built.

    timestep [s]; impratio [-]; contact_time_constant: of MuJoCo's soft contacts (``solref``)
    [s], None: twice the time step (MuJoCo's stiffest stable choice: at the default 0.02 s a
    fingertip pressing 5 N sinks centimetres into the object); noslip_iterations: of the no-slip
    solver (0: off); damping: viscous joint damping [N m s/rad], a number for every
    joint, a mapping joint -> number, or ``"urdf"`` (the URDF's ``<dynamics damping>``);
    stiffness: ``K`` [N m/rad] of the motors' pull back to the grasp posture (0: pure torque
    control); armature: rotor inertia reflected at every joint [kg m^2] (the motors' and
    gears'; dynamics only, the statics are unchanged; 0: the URDF links alone); links: whether
    the other links' primitive collision shapes collide with the object (the fingertip spheres
    always do).
    """

    timestep: float = DEFAULT_TIMESTEP
    impratio: float = DEFAULT_IMPRATIO
    contact_time_constant: float | None = None
    noslip_iterations: int = DEFAULT_NOSLIP_ITERATIONS
    damping: float | str | Mapping[str, float] = DEFAULT_DAMPING
    stiffness: float = 0.0
    armature: float = 0.0
    links: bool = False

    def __post_init__(self) -> None:
        for name in ("timestep", "impratio"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidInputError(name, v, "must be a finite number > 0")
        tc = self.contact_time_constant
        if tc is not None and not (isinstance(tc, (int, float)) and math.isfinite(tc) and tc > 0):
            raise InvalidInputError("contact_time_constant", tc, "must be a finite number > 0 [s], or None")
        if not (isinstance(self.noslip_iterations, int) and self.noslip_iterations >= 0):
            raise InvalidInputError("noslip_iterations", self.noslip_iterations, "must be an integer >= 0")
        if not (isinstance(self.armature, (int, float)) and math.isfinite(self.armature) and self.armature >= 0):
            raise InvalidInputError("armature", self.armature, "must be a finite number >= 0 [kg m^2]")
        if not (isinstance(self.stiffness, (int, float)) and math.isfinite(self.stiffness) and self.stiffness >= 0):
            raise InvalidInputError("stiffness", self.stiffness, "must be a finite number >= 0 [N m/rad]")

    @property
    def solref(self) -> tuple[float, float]:
        """MuJoCo's ``solref`` of every contact: time constant [s], damping ratio 1."""
        tc = 2.0 * self.timestep if self.contact_time_constant is None else self.contact_time_constant
        return (float(tc), 1.0)


@dataclass(frozen=True, eq=False)
class Scene:
    """A compiled MuJoCo scene of a hand grasp, with handgrasp's names for its parts.

    model: the ``mujoco.MjModel``; grasp: the hand grasp it was built from; options;
    joint_qpos, joint_dof, actuators: per joint in handgrasp's model order, MuJoCo's qpos and
    dof addresses and actuator ids; object_body, object_qpos: the object's body id and the
    qpos address of its free joint; pair_geoms: per grasp contact, the fingertip geom id;
    tip_geoms: finger -> geom id of every fingertip sphere; object_geom: the object's geom id.
    """

    model: Any
    grasp: HandGrasp
    options: SceneOptions
    joint_qpos: np.ndarray
    joint_dof: np.ndarray
    actuators: np.ndarray
    object_body: int
    object_qpos: int
    object_geom: int
    pair_geoms: tuple[int, ...]
    tip_geoms: Mapping[str, int] = field(repr=False)

    @property
    def fingers(self) -> tuple[str, ...]:
        return self.grasp.fingers

    def initial_state(self) -> Any:
        """A ``mujoco.MjData`` at the grasp: the hand at its posture, the object at its pose, at rest."""
        data = mujoco.MjData(self.model)
        data.qpos[self.joint_qpos] = self.grasp.posture.values
        pose = self.grasp.object.pose
        data.qpos[self.object_qpos : self.object_qpos + 3] = pose.position
        data.qpos[self.object_qpos + 3 : self.object_qpos + 7] = wxyz(pose.rotation)
        mujoco.mj_forward(self.model, data)
        return data

    def body_name(self, geom: int) -> str:
        return mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, int(self.model.geom_bodyid[geom])) or ""


def wxyz(rotation: np.ndarray) -> np.ndarray:
    """MuJoCo's quaternion ``(w, x, y, z)`` of a rotation matrix."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rotation, dtype=float).reshape(9))
    return q


# ---------------------------------------------------------------------------------------------
# The hand


_PRIMITIVES = ("box", "cylinder", "sphere", "capsule")


def urdf_spec(urdf_path: Path) -> Any:
    """A ``mujoco.MjSpec`` of a URDF file: visual elements and mesh collision shapes removed
    (no mesh file is read), fixed links kept as bodies, inertias from ``<inertial>`` only
    (rebalanced where a URDF's violate the triangle inequality: the masses and centres of mass
    are kept, so the statics are unchanged)."""
    try:
        root = ET.fromstring(Path(urdf_path).read_text(encoding="utf-8"))
    except (OSError, ET.ParseError) as err:
        raise SimulationError("hand.urdf", str(urdf_path), f"cannot read the URDF for MuJoCo: {err}") from err
    for link in root.iter("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
        for collision in link.findall("collision"):
            geometry = collision.find("geometry")
            if geometry is None or not any(geometry.find(kind) is not None for kind in _PRIMITIVES):
                link.remove(collision)
    for old in root.findall("mujoco"):
        root.remove(old)
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(
        extension,
        "compiler",
        fusestatic="false",
        discardvisual="true",
        balanceinertia="true",
        inertiafromgeom="false",
    )
    try:
        return mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    except ValueError as err:
        raise SimulationError("hand.urdf", str(urdf_path), f"MuJoCo cannot read it: {err}") from err


def _body_of_frame(grasp: HandGrasp, frame: str) -> tuple[str, np.ndarray]:
    """The link (MuJoCo body) a Pinocchio frame is fixed to, and that frame's rotation and
    translation taken into the link's frame (4 x 4)."""
    import pinocchio as pin

    model = grasp.posture.hand.model
    fid = model.getFrameId(frame)
    body = fid
    while model.frames[body].type != pin.FrameType.BODY and body != 0:
        body = model.frames[body].parentFrame
    oMb = grasp.posture.placement(model.frames[body].name)
    oMf = grasp.posture.placement(frame)
    return model.frames[body].name, (oMb.inverse() * oMf).homogeneous


def _find(spec: Any, kind: str, name: str) -> Any:
    """The spec's ``kind`` element (body, joint) named ``name``, or None (``spec.body(name)``
    in MjSpec 4; MjSpec 3.2 finds bodies only, so the list is searched)."""
    finder = getattr(spec, kind, None)
    if not callable(finder):
        finder = getattr(spec, f"find_{kind}", None)
    if callable(finder):
        return finder(name)
    return next((e for e in getattr(spec, f"{kind}s") if e.name == name), None)


def _set_damping(joint: Any, value: float) -> None:
    """Joint damping: a number in MjSpec 3, a vector ``[d, 0, 0]`` in MjSpec 4."""
    current = np.asarray(joint.damping, dtype=float)
    if current.ndim == 0:
        joint.damping = float(value)
    else:
        v = np.zeros_like(current)
        v[0] = value
        joint.damping = v


def _damping_values(options: SceneOptions, joint_names: tuple[str, ...]) -> dict[str, float] | None:
    """Damping per joint [N m s/rad]; None: the URDF's."""
    d = options.damping
    if isinstance(d, str):
        if d != "urdf":
            raise InvalidInputError("damping", d, "must be a number [N m s/rad], a mapping joint -> number, or 'urdf'")
        return None
    values = dict.fromkeys(joint_names, DEFAULT_DAMPING if isinstance(d, Mapping) else float(d))
    if isinstance(d, Mapping):
        for joint, v in d.items():
            if joint not in values:
                raise InvalidInputError(f"damping.{joint}", v, f"unknown joint; joints: {', '.join(joint_names)}")
            values[joint] = float(v)
    for joint, v in values.items():
        if not (math.isfinite(v) and v >= 0):
            raise InvalidInputError(f"damping.{joint}", v, "must be a finite number >= 0 [N m s/rad]")
    return values


def add_hand_geoms(spec: Any, grasp: HandGrasp, mu: float, links: bool, solref: tuple[float, float]) -> None:
    """The fingertip spheres (every finger of the hand; those of the grasp's contacts collide
    through their pairs only) and, with ``links``, the URDF's other collision primitives."""
    hand = grasp.posture.hand
    for geom in list(spec.geoms):
        geom.contype, geom.conaffinity = _HAND_BITS if links else (0, 0)
        geom.condim = 3
        geom.friction = [mu, 0.0, 0.0]
        geom.solref = list(solref)
    in_grasp = set(grasp.fingers)
    for tip in hand.fingertips.values():
        body_name, T = _body_of_frame(grasp, tip.frame)
        body = _find(spec, "body", body_name)
        if body is None:
            raise SimulationError(
                f"hand.fingertips.{tip.finger}.frame", tip.frame, f"MuJoCo has no body {body_name!r} for this frame"
            )
        for geom in body.geoms:  # the URDF's own tip shape: handgrasp's sphere replaces it
            geom.contype = geom.conaffinity = 0
        geom = body.add_geom(
            name=_tip_geom(tip.finger),
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[tip.radius, 0.0, 0.0],
            pos=T[:3, :3] @ np.asarray(tip.center) + T[:3, 3],
        )
        geom.contype, geom.conaffinity = (0, 0) if tip.finger in in_grasp else _HAND_BITS
        geom.condim = 3
        geom.friction = [mu, 0.0, 0.0]
        geom.solref = list(solref)


def add_motors(spec: Any, grasp: HandGrasp, options: SceneOptions) -> None:
    """One motor per joint: force ``ctrl + K (q0 - q)`` (``ctrl`` the commanded torque [N m]),
    clipped to the grasp's effort bounds; the joints' damping; no joint friction."""
    hand = grasp.posture.hand
    upper = np.asarray(grasp.effort_limits, dtype=float)
    lower = -upper if grasp.effort_lower is None else np.asarray(grasp.effort_lower, dtype=float)
    damping = _damping_values(options, hand.joint_names)
    K = float(options.stiffness)
    for j, name in enumerate(hand.joint_names):
        joint = _find(spec, "joint", name)
        if joint is None:
            raise SimulationError("hand.urdf", name, "MuJoCo's model of the URDF has no joint of this name")
        joint.frictionloss = 0.0
        joint.armature = float(options.armature)
        if damping is not None:
            _set_damping(joint, damping[name])
        act = spec.add_actuator(name=f"handgrasp_motor_{name}", target=name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.gainprm = [1.0] + [0.0] * 9
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.biasprm = [K * float(grasp.posture.values[j]), -K] + [0.0] * 8
        lo, hi = float(lower[j]), float(upper[j])
        if math.isfinite(lo) and math.isfinite(hi):
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [lo, hi]
        else:
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE


# ---------------------------------------------------------------------------------------------
# The object


def object_inertia(obj: GraspObject, mass: float) -> np.ndarray:
    """The 3 x 3 inertia [kg m^2] about the centre of mass, object-frame axes, of a uniform
    solid of the object's shape and ``mass`` (a mesh: trimesh's, scaled to the mass)."""
    if isinstance(obj, Sphere):
        return np.eye(3) * 0.4 * mass * obj.radius**2
    if isinstance(obj, Box):
        a, b, c = np.asarray(obj.size, dtype=float) ** 2
        return np.diag([b + c, a + c, a + b]) * mass / 12.0
    if isinstance(obj, Cylinder):
        r2, h2 = obj.radius**2, obj.height**2
        side = mass * (3.0 * r2 + h2) / 12.0
        return np.diag([side, side, 0.5 * mass * r2])
    if isinstance(obj, MeshObject):
        mesh = obj.mesh
        return np.asarray(mesh.moment_inertia, dtype=float) * (mass / float(mesh.mass))
    raise SimulationError("object.type", type(obj).__name__, "MuJoCo scenes know spheres, boxes, cylinders and meshes")


def add_object(spec: Any, obj: GraspObject, mu: float, solref: tuple[float, float]) -> None:
    """The object as a free body at its pose (body frame = the object frame), with its mass,
    centre of mass and the inertia of :func:`object_inertia`, and its collision shape."""
    if not obj.mass:
        raise SimulationError("object.mass", obj.mass, "the simulation needs the object's mass [kg] > 0")
    body = spec.worldbody.add_body(name=OBJECT_BODY, pos=obj.pose.position, quat=wxyz(obj.pose.rotation))
    body.add_freejoint(name=OBJECT_BODY)
    body.explicitinertial = True
    body.mass = float(obj.mass)
    body.ipos = np.asarray(obj.center_of_mass, dtype=float)
    body.fullinertia = object_inertia(obj, float(obj.mass))[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]
    kind: dict[str, Any]
    if isinstance(obj, Sphere):
        kind = {"type": mujoco.mjtGeom.mjGEOM_SPHERE, "size": [obj.radius, 0.0, 0.0]}
    elif isinstance(obj, Box):
        kind = {"type": mujoco.mjtGeom.mjGEOM_BOX, "size": np.asarray(obj.size, dtype=float) / 2}
    elif isinstance(obj, Cylinder):
        kind = {"type": mujoco.mjtGeom.mjGEOM_CYLINDER, "size": [obj.radius, obj.height / 2, 0.0]}
    elif isinstance(obj, MeshObject):  # MuJoCo collides with the mesh's convex hull
        spec.add_mesh(
            name=OBJECT_GEOM,
            uservert=np.asarray(obj.mesh.vertices, dtype=float).reshape(-1).tolist(),
            userface=np.asarray(obj.mesh.faces, dtype=int).reshape(-1).tolist(),
        )
        kind = {"type": mujoco.mjtGeom.mjGEOM_MESH, "meshname": OBJECT_GEOM}
    else:
        raise SimulationError("object.type", type(obj).__name__, "MuJoCo scenes know spheres, boxes, cylinders, meshes")
    geom = body.add_geom(name=OBJECT_GEOM, **kind)
    geom.contype, geom.conaffinity = _OBJECT_BITS
    geom.condim = 3
    geom.friction = [mu, 0.0, 0.0]
    geom.solref = list(solref)


# ---------------------------------------------------------------------------------------------
# The scene


def build_scene(grasp: HandGrasp, options: SceneOptions | None = None) -> Scene:
    """The compiled MuJoCo scene of ``grasp`` (see the module's docstring for what it holds).
    Raises :class:`~handgrasp.core.exceptions.SimulationError` for what MuJoCo cannot pose
    (``sfcl`` contacts, no object mass, a fingertip frame on no link)."""
    options = options or SceneOptions()
    params = [
        contact_parameters(fc.model, fc.mu, fc.mu_t, f"contacts[{i}]") for i, fc in enumerate(grasp.finger_contacts)
    ]
    mu_least = min(fc.mu for fc in grasp.finger_contacts)
    hand = grasp.posture.hand
    spec = urdf_spec(hand.urdf_path)
    spec.option.timestep = float(options.timestep)
    spec.option.impratio = float(options.impratio)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.noslip_iterations = int(options.noslip_iterations)
    spec.option.gravity = np.asarray(grasp.gravity, dtype=float)
    add_hand_geoms(spec, grasp, mu_least, options.links, options.solref)
    add_motors(spec, grasp, options)
    add_object(spec, grasp.object, mu_least, options.solref)
    for fc, p in zip(grasp.finger_contacts, params):
        spec.add_pair(
            name=f"handgrasp_pair_{fc.finger}",
            geomname1=_tip_geom(fc.finger),
            geomname2=OBJECT_GEOM,
            condim=p.condim,
            friction=list(p.friction),
            solref=list(options.solref),
        )
    try:
        model = spec.compile()
    except ValueError as err:
        raise SimulationError("hand.urdf", str(hand.urdf_path), f"MuJoCo cannot compile the scene: {err}") from err

    def jid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    joints = [jid(name) for name in hand.joint_names]
    obj_joint = jid(OBJECT_BODY)
    tips = {finger: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, _tip_geom(finger)) for finger in hand.fingertips}
    return Scene(
        model=model,
        grasp=grasp,
        options=options,
        joint_qpos=np.array([model.jnt_qposadr[j] for j in joints]),
        joint_dof=np.array([model.jnt_dofadr[j] for j in joints]),
        actuators=np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"handgrasp_motor_{n}") for n in hand.joint_names]
        ),
        object_body=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY),
        object_qpos=int(model.jnt_qposadr[obj_joint]),
        object_geom=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, OBJECT_GEOM),
        pair_geoms=tuple(tips[f] for f in grasp.fingers),
        tip_geoms=tips,
    )
