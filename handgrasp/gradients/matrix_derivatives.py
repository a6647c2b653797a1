"""How ``G``, ``J`` and ``g`` of a hand grasp change with the posture: ``dG/dq``, ``dJ/dq``, ``dg/dq``.

The grasp at a posture is built as :func:`~handgrasp.hand.hand_grasp.grasp_at_posture` builds
it: each contact is the object's surface point nearest the fingertip sphere's centre ``c(q)``,
its inward normal ``n = -n_out(c)`` the surface's there, its frame ``[t1 t2 n]`` the canonical
one (or the given ``t1`` projected). As ``q`` moves, the contact point slides on the object and
the frame turns with the normal; both are differentiated here exactly:

- ``dc/dq``: the translational Jacobian of the sphere's centre (Pinocchio, LOCAL_WORLD_ALIGNED);
- the surface map ``c -> (p, n_out)``: in closed form for a sphere
  (``n_out = (c - o) / |c - o|``, ``p = o + R n_out``), a box or a cylinder (the centre outside:
  ``p`` the clipped point, ``n_out = (c - p) / |c - p|``); for meshes by central differences of
  the object's own surface query (step :data:`SURFACE_STEP`), the one place where a derivative
  is numerical;
- ``dJ/dq``: the time variation of the tip frame's Jacobian along each joint
  (``computeJointJacobiansTimeVariation`` with ``v = e_k``), shifted to the moving contact point;
- ``dg/dq``: ``computeGeneralizedGravityDerivatives``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..core.vectors import cross, skew
from ..hand.hand_grasp import HandGrasp
from ..hand.objects import Box, Cylinder, GraspObject, Sphere

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: Step [m] of the central differences of a non-spherical object's surface query.
SURFACE_STEP = 1e-6


@dataclass(frozen=True, eq=False)
class GraspDerivatives:
    """Derivatives of a hand grasp's matrices with respect to each joint (model order), per rad
    (or per m for a prismatic joint).

    grasp_map: ``(n, 6, m)``, row ``k`` is ``dG/dq_k``; jacobian: ``(n, m, n)``, ``dJ/dq_k``;
    gravity_torques: ``(n, n)``, ``dg/dq_k`` [N m/rad]; points: ``(n, k, 3)`` the contact points'
    motion [m/rad]; normals: ``(n, k, 3)`` the inward normals' [1/rad]; exact_surface: False when
    the object's surface map was differentiated numerically (a mesh). ``jacobian`` and
    ``gravity_torques`` are None when not computed (``grasp_derivatives(..., bounds=False)``).
    """

    grasp_map: np.ndarray
    jacobian: np.ndarray | None
    gravity_torques: np.ndarray | None
    points: np.ndarray
    normals: np.ndarray
    exact_surface: bool


def _outside_local(obj: GraspObject, p: np.ndarray) -> np.ndarray | None:
    """``dq/dp`` (object frame) of the nearest surface point ``q`` of a box or cylinder to a
    point ``p`` outside it (None inside, or on a cylinder's axis): the clipped-point formulas
    of their surface queries, differentiated."""
    if type(obj) is Box:
        h = obj.size / 2
        if not np.any(np.abs(p) > h):
            return None
        return np.diag((np.abs(p) < h).astype(float))
    if type(obj) is Cylinder:
        rho = float(np.hypot(p[0], p[1]))
        hz = obj.height / 2
        if rho <= 1e-12 or not (rho > obj.radius or abs(p[2]) > hz):
            return None
        dq = np.zeros((3, 3))
        if rho > obj.radius:  # q_xy = R u, u = p_xy / rho
            u = p[:2] / rho
            dq[:2, :2] = obj.radius * (np.eye(2) - np.outer(u, u)) / rho
        else:
            dq[:2, :2] = np.eye(2)
        dq[2, 2] = 1.0 if abs(p[2]) < hz else 0.0
        return dq
    return None


def surface_derivatives(obj: GraspObject, center: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(dp/dc, dn_out/dc)`` (3 x 3 each) of the object's surface point nearest ``center`` [m]
    and of its outward normal: closed forms for a :class:`Sphere`, and for a :class:`Box` or
    :class:`Cylinder` with ``center`` outside (``n = (c - p) / |c - p|``); central differences
    of the surface query else (meshes)."""
    center = np.asarray(center, dtype=float)
    if type(obj) is Sphere:
        d = center - obj.pose.position
        r = float(np.linalg.norm(d))
        n = d / r
        dn = (np.eye(3) - np.outer(n, n)) / r
        return obj.radius * dn, dn
    R = obj.pose.rotation
    local = _outside_local(obj, R.T @ (center - obj.pose.position))
    if local is not None:
        s = obj.closest_surface(center)
        dp = R @ local @ R.T
        n = s.normal
        return dp, (np.eye(3) - np.outer(n, n)) @ (np.eye(3) - dp) / float(s.distance)
    dp = np.empty((3, 3))
    dn = np.empty((3, 3))
    for a in range(3):
        e = np.zeros(3)
        e[a] = SURFACE_STEP
        plus, minus = obj.closest_surface(center + e), obj.closest_surface(center - e)
        dp[:, a] = (plus.point - minus.point) / (2 * SURFACE_STEP)
        dn[:, a] = (plus.normal - minus.normal) / (2 * SURFACE_STEP)
    return dp, dn


def _frame_derivative(normal: np.ndarray, t1: np.ndarray, given: np.ndarray | None, dn: np.ndarray):
    """``(dt1, dt2)`` ``(n, 3)`` of the frame ``[t1 t2 n]`` for normal motions ``dn (n, 3)``:
    ``t1 = normalize(e - (e.n) n)`` with ``e`` the given tangent or the canonical axis (fixed
    away from ties of ``|n_k|``), ``t2 = n x t1``."""
    if given is None:
        e = np.zeros(3)
        e[int(np.argmin(np.abs(normal)))] = 1.0
    else:
        e = np.asarray(given, dtype=float)
    v = e - (e @ normal) * normal
    length = float(np.linalg.norm(v))
    dv = -(dn @ e)[:, None] * normal[None, :] - (e @ normal) * dn
    dt1 = (dv - (dv @ t1)[:, None] * t1[None, :]) / length
    dt2 = cross(dn, t1) + cross(normal, dt1)
    return dt1, dt2


def grasp_derivatives(hand_grasp: HandGrasp, bounds: bool = True) -> GraspDerivatives:
    """``dG/dq``, ``dJ/dq``, ``dg/dq`` of ``hand_grasp`` (:class:`GraspDerivatives`); with
    ``bounds=False`` only ``dG/dq`` (what the force-closure margin needs; ``jacobian`` and
    ``gravity_torques`` are None)."""
    posture = hand_grasp.posture
    hand = posture.hand
    model = hand.model
    n = hand.n
    q = np.asarray(posture.q)
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    # dJ_frame/dq_k: the time variation of the Jacobians along v = e_k, one pass per joint
    frame_ids = [model.getFrameId(lc.frame) for lc in hand_grasp.located]
    J6 = np.array([pin.getFrameJacobian(model, data, f, _LWA) for f in frame_ids])  # (k, 6, n)
    dJ6 = np.empty((n,) + J6.shape)
    tv = model.createData()
    for j in range(n if bounds else 0):
        v = np.zeros(model.nv)
        v[j] = 1.0
        pin.computeJointJacobiansTimeVariation(model, tv, q, v)
        pin.updateFramePlacements(model, tv)
        for i, f in enumerate(frame_ids):
            dJ6[j, i] = pin.getFrameJacobianTimeVariation(model, tv, f, _LWA)
    origins = np.array([data.oMf[f].translation for f in frame_ids])
    contacts = hand_grasp.grasp.contacts
    k, m = len(contacts), hand_grasp.grasp.m
    obj = hand_grasp.object
    dP = np.empty((n, k, 3))
    dN = np.empty((n, k, 3))
    dG = np.zeros((n, 6, m))
    dJ = np.zeros((n, m, n))
    offsets = hand_grasp.grasp.offsets
    for i, (lc, c) in enumerate(zip(hand_grasp.located, contacts)):
        centre = np.asarray(lc.sphere_center)
        # the centre is a point of the tip's link: its Jacobian is the frame's shifted to it
        Jc = J6[i, :3] - skew(centre - origins[i]) @ J6[i, 3:]
        dp_dc, dn_dc = surface_derivatives(obj, centre)
        dp = (dp_dc @ Jc).T  # (n, 3)
        dn = -(dn_dc @ Jc).T  # the inward normal
        dt1, dt2 = _frame_derivative(c.normal, c.tangent1, c.t1, dn)
        dP[:, i], dN[:, i] = dp, dn
        p = c.position
        at = offsets[i]
        for col, (d, dd) in enumerate(((c.tangent1, dt1), (c.tangent2, dt2), (c.normal, dn))):
            dG[:, :3, at + col] = dd
            dG[:, 3:, at + col] = cross(dp, d) + cross(p, dd)
        if c.is_soft:
            dG[:, 3:, at + 3] = dn
        if not bounds:
            continue
        # J rows: R^T J_p(p) with J_p(p) = Jv - [p - o]x Jw for p taken on the link
        R = c.frame
        Jw = J6[i, 3:]
        Jp = J6[i, :3] - skew(lc.point - origins[i]) @ Jw
        dR = np.stack([dt1, dt2, dn], axis=-1)  # (n, 3, 3) columns
        for j in range(n):
            do = J6[i, :3, j]
            dJp = dJ6[j, i, :3] - skew(dp[j] - do) @ Jw - skew(lc.point - origins[i]) @ dJ6[j, i, 3:]
            dJ[j, at : at + 3] = dR[j].T @ Jp + R.T @ dJp
            if c.is_soft:
                dJ[j, at + 3] = dn[j] @ Jw + c.normal @ dJ6[j, i, 3:]
    if not bounds:
        return GraspDerivatives(dG, None, None, dP, dN, type(obj) in (Sphere, Box, Cylinder))
    gmodel = pin.Model(model)
    gmodel.gravity = pin.Motion(np.asarray(hand_grasp.gravity, dtype=float), np.zeros(3))
    dg_dq = pin.computeGeneralizedGravityDerivatives(gmodel, gmodel.createData(), q)  # (n, nv): d g / d v
    dg = np.array(dg_dq).T.copy()
    return GraspDerivatives(dG, dJ, dg, dP, dN, type(obj) in (Sphere, Box, Cylinder))
