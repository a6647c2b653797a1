# Allegro right hand holding a 4 cm sphere of 100 g in its palm, four soft fingertips.
# `handgrasp analyze examples/allegro_sphere.yaml --json --matrices`
description: Allegro right hand, four sfce fingertips on a sphere (r = 0.04 m, 0.1 kg) brought into contact by contact IK
hand: allegro_right_hand
posture: {joint_0.0: 0.0, joint_1.0: 0.6, joint_2.0: 0.6, joint_3.0: 0.6,
          joint_4.0: 0.0, joint_5.0: 0.6, joint_6.0: 0.6, joint_7.0: 0.6,
          joint_8.0: 0.0, joint_9.0: 0.6, joint_10.0: 0.6, joint_11.0: 0.6,
          joint_12.0: 1.0, joint_13.0: 0.6, joint_14.0: 0.5, joint_15.0: 0.5}
object: {type: sphere, radius: 0.04, position: [0.08, 0.0, 0.06], orientation: [0, 0, 0, 1], mass: 0.1}
contacts:
  - {finger: index,  model: sfce, mu: 0.5, mu_t: 0.005}
  - {finger: middle, model: sfce, mu: 0.5, mu_t: 0.005}
  - {finger: ring,   model: sfce, mu: 0.5, mu_t: 0.005}
  - {finger: thumb,  model: sfce, mu: 0.5, mu_t: 0.005}
# contact IK: fingertips onto the sphere, every other link kept 1 mm off it (without the margin the
# index and ring fingers' distal boxes end 2.3 and 4.35 mm inside the sphere)
ik: {collision_margin: 0.001}
gravity: [0, 0, -9.81]
force_bounds: [-20, 20]
