# Go2 at its standing posture with the base moved over a grid, the feet held where they
# stand (rolling 2.26 cm spheres about the foot frames): where can it stand within its
# motors' torques? The stance sweep answers each sample with handgrasp.robot.analyze_stance.
#   handgrasp sweep examples/robots/go2_base_shift_sweep.yaml --out out/go2_base_shift
#   handgrasp plot out/go2_base_shift --x "base_shift[0]" --y "base_shift[1]" --value can_stand
name: go2_base_shift
base:
  robot: go2
  posture: standing
  base_shift: [0.0, 0.0, 0.0]
  contacts:
    - {foot: FL, radius: 0.0226, mu: 0.6}
    - {foot: FR, radius: 0.0226, mu: 0.6}
    - {foot: RL, radius: 0.0226, mu: 0.6}
    - {foot: RR, radius: 0.0226, mu: 0.6}
  least_friction: false
parameters:
  base_shift[0]: {from: -0.2, to: 0.2, num: 5}
  base_shift[1]: {from: -0.2, to: 0.2, num: 5}
sampling: grid
analyses: {push: false, least_friction: false}
