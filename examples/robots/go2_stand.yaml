# Unitree Go2 standing on flat ground at the SRDF's "standing" posture (base 0.335 m up),
# four point feet (the lowest point of each foot's collision mesh), mu = 0.6.
# Answers: can it stand, MAXDET forces and joint torques, the payload on its base,
# the sideways push it resists at the base, and the least friction it needs.
robot: go2
posture: standing
contacts:
  - {foot: FL, mu: 0.6}
  - {foot: FR, mu: 0.6}
  - {foot: RL, mu: 0.6}
  - {foot: RR, mu: 0.6}
push:
  direction: [0, 1, 0]   # a sideways push at the base's origin; its capacity is reported [N]
description: Go2 standing on flat ground (SRDF standing posture), point feet, mu 0.6
