# Random samples: how friction, contact model and payload mass change the Allegro grasp of
# examples/allegro_sphere.yaml (sphere r = 4 cm at x = 8 cm, z = 6 cm), with the sphere moved
# a little around that pose.
#   handgrasp sweep examples/sweeps/allegro_friction_random.yaml --out out/friction --csv
#   handgrasp plot out/friction --x "contacts[*].mu" --by "contacts[*].model" --value capacity.payload.answer --bins 8
name: allegro_friction_random
base: ../allegro_sphere.yaml
parameters:
  "contacts[*].mu": {from: 0.15, to: 1.0, log: true}     # every contact; log-uniform
  "contacts[*].model": [pcwf, sfce, sfcl]
  object.mass: {from: 0.05, to: 0.5}                     # the sphere's weight is part of the task wrench
  object.position[0]: {from: 0.075, to: 0.085}
  effort_limits: [15.0, 2.0]                              # the URDF's, or weaker motors [N m]
sampling: {random: 400, seed: 7}
contact_ik: {warm_start: true}
analyses:
  force_closure: true
  existence: {hold: document}
  capacity:
    payload: {direction: payload, limiting: true}
chunk_size: 100
