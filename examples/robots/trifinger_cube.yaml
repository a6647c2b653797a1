# TriFinger (three finger_edu fingers 120 degrees apart, handgrasp.hand.trifinger) holding
# the 65 mm, 94 g cube of the real platform 6 cm above the table's centre. finger0 presses
# the cube's +x face, finger120 and finger240 pinch its +y and -y faces; the contact IK
# moves the fingertips (9.5 mm spheres) onto the faces from the posture below. Effort limits
# are the motors' 0.36 N m per joint.
hand: trifinger
posture:
  finger0_base_to_upper_joint: 0.0
  finger0_upper_to_middle_joint: 0.5
  finger0_middle_to_lower_joint: -1.5
  finger120_base_to_upper_joint: 0.0
  finger120_upper_to_middle_joint: 0.5
  finger120_middle_to_lower_joint: -1.5
  finger240_base_to_upper_joint: 0.0
  finger240_upper_to_middle_joint: 0.5
  finger240_middle_to_lower_joint: -1.5
ik: {collision_margin: null}  # the lower link's mesh ends in the fingertip: it touches the cube where the tip does
object:
  type: box
  size: [0.065, 0.065, 0.065]
  position: [0.0, 0.0, 0.06]
  mass: 0.094
contacts:
  - {finger: finger0, mu: 0.8}
  - {finger: finger120, mu: 0.8}
  - {finger: finger240, mu: 0.8}
description: TriFinger holding a 94 g cube 6 cm above the table, mu 0.8, motor limits 0.36 N m
