"""Allegro right hand holding a sphere: force closure, payload, optimal forces, joint torques.

Problem: the Allegro hand (URDF from example-robot-data) closes four soft fingertips on a
sphere of radius 4 cm in its palm. Does the grasp have force closure? What is the heaviest
payload it can hold against gravity with the URDF's joint-effort limits, and which joint
limits it? Which contact forces and joint torques hold the sphere's own 100 g?

Steps: 1. load the hand and bring the fingertips into contact (contact IK); 2. the grasp at
that posture (G, J, g(q)); 3. force closure; 4. optimal forces and joint torques for the
sphere's weight; 5. payload capacity and the joint that limits it; 6. cross checks by an
independent route (Pinocchio's RNEA with the contact forces applied; cvxpy).

Run: ``python examples/allegro_sphere.py``
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from handgrasp import CapacityProblem, ExistenceProblem, ForceClosureProblem, OptimizationProblem, get_solver
from handgrasp.hand.contact_ik import solve_contact_ik
from handgrasp.hand.hand_grasp import FingerContact, grasp_at_posture, joint_torque_report
from handgrasp.hand.model import load_hand
from handgrasp.hand.objects import Pose, Sphere

GRAVITY = np.array([0.0, 0.0, -9.81])
ROUGH_POSTURE = {f"joint_{i}.0": v for i, v in enumerate([0, 0.6, 0.6, 0.6] * 3 + [1.0, 0.6, 0.5, 0.5])}


def main() -> None:
    # 1. hand, object, contact IK ----------------------------------------------------------
    hand = load_hand("allegro_right_hand")
    sphere = Sphere(0.04, pose=Pose(np.array([0.08, 0.0, 0.06])), mass=0.1)
    ik = solve_contact_ik(hand, hand.at(ROUGH_POSTURE), sphere)
    print(f"1. contact IK: {ik.message()}")
    for finger, gap in ik.gaps.items():
        print(f"   {finger:7s} gap {gap:+.2e} m")

    # 2. the grasp at that posture ---------------------------------------------------------
    fingers = [FingerContact(name, "sfce", mu=0.5, mu_t=0.005) for name in ("index", "middle", "ring", "thumb")]
    hg = grasp_at_posture(ik.posture, sphere, fingers, gravity=GRAVITY)
    spec = hg.to_spec()
    print(f"2. grasp: {spec.grasp.k} contacts, m = {spec.grasp.m}, J is {hg.jacobian.shape[0]} x {hg.jacobian.shape[1]}")
    print(f"   wrench the fingers must apply (the sphere's weight): {np.round(spec.wrench, 4).tolist()}")

    native = get_solver("native")
    # 3. force closure ----------------------------------------------------------------------
    fc = native.force_closure(ForceClosureProblem(spec.grasp))
    print(f"3. force closure: {'yes' if fc.has_force_closure else 'no'} (rank {fc.rank}, margin {fc.margin:.4f})")

    # 4. optimal forces and joint torques ----------------------------------------------------
    opt = native.optimization(OptimizationProblem(spec.grasp, spec.bounds, spec.wrench))
    print(f"4. optimal forces ({opt.status}, objective {opt.objective:.6f}):")
    for finger, xi in zip(hg.fingers, spec.grasp.split(opt.force)):
        print(f"   {finger:7s} x = {np.array2string(xi, precision=4, suppress_small=True)} (t1, t2, normal, torsion)")
    print("   joint torques tau = J^T x + g(q), and their use of the limits:")
    for jt in joint_torque_report(spec, opt.force):
        print(f"   {jt.joint:11s} {jt.torque:+.4f} N m  ({jt.usage:6.1%} of the limit)")

    # 5. payload capacity -------------------------------------------------------------------
    per_kg = -GRAVITY  # wrench the fingers apply per kg of payload at the sphere's center
    d = np.concatenate([per_kg, np.zeros(3)])
    cap = native.capacity(CapacityProblem(spec.grasp, spec.bounds, d, base_wrench=spec.wrench))
    limits = sorted(set(np.round(hand.effort_limits, 4)))
    print(f"5. payload capacity: {cap.capacity:.4f} kg on top of the sphere ({cap.status}),")
    print(f"   with the URDF's effort limits ({limits} N m per joint)")
    beyond = native.existence(ExistenceProblem(spec.grasp, spec.bounds, spec.wrench + 1.01 * cap.capacity * d))
    limiting = beyond.certificate.active_bounds(spec.bounds, spec.grasp.m, top=3) if beyond.certificate else []
    names = hg.joint_names
    print("   1% above it the grasp fails; the certificate names the limits that block it:")
    for label, weight in limiting:
        kind, index = label.split("[")
        j = int(index.rstrip("]"))
        print(f"   {kind}[{names[j] if kind.startswith('tau') else j}]  (multiplier {weight:.3f})")

    # 6. cross checks -----------------------------------------------------------------------
    model = hand.model.copy()
    model.gravity.linear = GRAVITY
    data = model.createData()
    q = ik.posture.q
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    for located, c, xi in zip(hg.located, spec.grasp.contacts, spec.grasp.split(opt.force)):
        frame = model.frames[model.getFrameId(located.frame)]
        force_world = -(c.frame @ xi[:3])  # the object pushes back on the finger
        moment_world = -(c.normal * xi[3]) if xi.size == 4 else np.zeros(3)
        joint_placement = data.oMi[frame.parentJoint]
        arm = located.point - joint_placement.translation
        f_local = joint_placement.rotation.T @ force_world
        m_local = joint_placement.rotation.T @ (moment_world + np.cross(arm, force_world))
        fext[frame.parentJoint] += pin.Force(f_local, m_local)
    tau_rnea = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv), fext)
    tau = opt.joint_torques
    print(f"6. |J^T x + g - rnea(q, 0, 0, f_ext)| = {np.abs(tau - tau_rnea).max():.2e} N m")
    ref = get_solver("cvxpy").optimization(OptimizationProblem(spec.grasp, spec.bounds, spec.wrench))
    print(f"   cvxpy objective {ref.objective:.6f} vs native {opt.objective:.6f}")


if __name__ == "__main__":
    main()
