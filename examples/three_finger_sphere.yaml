# handgrasp's own three-finger test hand holding a 3.5 cm sphere of 50 g above its palm,
# three point contacts brought into contact by contact IK.
#   handgrasp analyze examples/three_finger_sphere.yaml
name: three_finger_sphere
description: three_finger_hand, three pcwf fingertips on a sphere (r = 0.035 m, 0.05 kg) above the palm
hand: three_finger_hand
posture: {f0_j1: 0.3, f0_j2: 0.3, f0_j3: 0.3,
          f1_j1: 0.3, f1_j2: 0.3, f1_j3: 0.3,
          f2_j1: 0.3, f2_j2: 0.3, f2_j3: 0.3}
object:
  type: sphere
  radius: 0.035
  position: [0.005, 0.002, 0.10]
  mass: 0.05
contacts:
  - {finger: f0, model: pcwf, mu: 0.6}
  - {finger: f1, model: pcwf, mu: 0.6}
  - {finger: f2, model: pcwf, mu: 0.6}
# collision_margin: null: the plain contact IK (the default 1 mm margin: docs/hand_documents.md)
ik: {tolerance: 1.0e-7, max_iterations: 100, collision_margin: null}
gravity: [0, 0, -9.81]
external_wrench: [0, 0, 0, 0, 0, 0.002]
effort_limits: {f0_j1: 0.8}
force_bounds: {lower: -5, upper: 5}
weights: [1, 1, 1]
contact_tolerance: 0.001
