# Allegro right hand holding spheres of several radii at several places in its palm.
#   handgrasp sweep examples/sweeps/allegro_spheres.yaml --out out/allegro_spheres
#   handgrasp plot out/allegro_spheres --x "object.position[0]" --y object.radius --value force_closure.margin
# Format: see the docstring of handgrasp/sweep/spec.py.
name: allegro_spheres
description: Allegro right hand, four soft fingertips, spheres of radius 3.5-4.5 cm at x = 7-9 cm, z = 5-7 cm
base: ../allegro_sphere.yaml          # the hand grasp document each sample starts from (its contact IK keeps the other links 1 mm off)
parameters:
  object.radius: [0.035, 0.04, 0.045]
  object.position[2]: {from: 0.05, to: 0.07, num: 3}
  object.position[0]: {from: 0.07, to: 0.09, num: 5}    # listed last: varies fastest, neighbours warm-start
sampling: grid
contact_ik: {warm_start: true, retry: true}
analyses:
  force_closure: true
  optimization: {wrench: document, joint_torques: false}   # the sphere's own weight (mass in the base)
  existence:
    hold: document
    shake_up: [0, 0, 5, 0, 0, 0]
  capacity:
    payload: {direction: payload, base: document, limiting: true}   # kg on top of the sphere's weight
  min_friction: {lower: 0.02, upper: 2.0, tolerance: 0.005}
chunk_size: 15
