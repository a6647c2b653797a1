# PAL TALOS in single support on its left foot: from "half_sitting", the right leg lifted
# (hip roll -0.15 rad, hip pitch -0.7, knee 1.2, ankle pitch -0.2: the right sole 8 cm up and
# clear of the left one) and the base shifted 9 cm to the left with the left sole held where it
# stands (base_shift: the left leg's joints are solved for it). The CoM is then over the left
# sole; its four corners carry the robot. Answers: it stands; the payload on the pelvis is
# limited by the left hip's roll motor; a forward push tips it over the sole's front edge.
robot: talos
posture:
  state: half_sitting
  leg_right_2_joint: -0.15
  leg_right_3_joint: -0.7
  leg_right_4_joint: 1.2
  leg_right_5_joint: -0.2
base_shift: [0.0, 0.09, 0.0]
contacts:
  - {foot: left, mu: 0.8}
push:
  direction: [1, 0, 0]
description: TALOS single support on the left sole (right leg lifted, base 9 cm left), mu 0.8
