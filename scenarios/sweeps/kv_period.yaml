# Where the guarantee starts to break: the proof assumes q_dot = u exactly and a
# continuous-time law. Soften the velocity servos (kv) and lengthen the control period
# (zero-order hold) and the paper's bounds are left.
name: sweep_kv_period
description: paper.yaml over servo stiffness kv x control period, 5 s each
base: ../paper.yaml
set:
  duration: 5.0
vary:
  physics.kv: [[2000, 600], [200, 60], [20, 6], [5, 1.5], [2, 0.6]]        # [N m s/rad]
  control_period: [0.001, 0.002, 0.005, 0.01, 0.02]                # [s]
