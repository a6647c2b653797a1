# PAL TALOS in double support at the SRDF's "half_sitting" posture: each flat foot is the
# four corners of its sole (the collision box of the ankle link, in the sole frame's plane),
# each corner a point contact with friction: the exact contact wrench cone of a rectangle.
robot: talos
posture: half_sitting
contacts:
  - {foot: left, mu: 0.8}
  - {foot: right, mu: 0.8}
payload:
  mass: 10.0            # a 10 kg load carried at the base (pelvis) origin
push:
  direction: [1, 0, 0]  # a forward push at the pelvis; its capacity is reported [N]
description: TALOS double support (half_sitting), sole corners, 10 kg on the pelvis, mu 0.8
