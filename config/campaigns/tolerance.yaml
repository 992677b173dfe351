# A tolerance dispersion of the rigid clearance model under PD control: each joint's radial
# clearance (0.2 mm nominal, machining tolerance +-0.05 mm as a truncated normal), each
# joint's friction coefficient (uniform 0.005-0.02) and the PD gains (normal, 5 % sigma).
# 200 runs of 24 s (~3 s wall each on one core).
#   python -m spacecraft_sim campaign config/campaigns/tolerance.yaml --out build/tolerance
#   python -m spacecraft_sim campaign-report build/tolerance
campaign:
  name: tolerance
  base: rigid_clearance
  set:
    control.mode: pd
  duration: 24.0
  seed: 20170101
  samples: 200
  timeout: 600
  dispersions:
    joint_1.clearance: {dist: truncated_normal, mean: 2.0e-4, std: 2.5e-5, low: 1.5e-4, high: 2.5e-4}
    joint_2.clearance: {dist: truncated_normal, mean: 2.0e-4, std: 2.5e-5, low: 1.5e-4, high: 2.5e-4}
    joint_1.friction: {dist: uniform, low: 0.005, high: 0.02}
    joint_2.friction: {dist: uniform, low: 0.005, high: 0.02}
    control.kp: {dist: normal, mean: 1000.0, std: 50.0}
    control.kd: {dist: normal, mean: 200.0, std: 10.0}
