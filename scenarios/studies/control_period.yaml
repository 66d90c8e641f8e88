# Study 1: the control period. The paper's scenario with u computed every T and held
# (zero-order hold), T a multiple of the 1 ms physics timestep; kappa_max = 1/T (the default).
# Both engines: the ideal one isolates sampling, MuJoCo adds the servo.
# Run: ppc-mujoco study control_period
study: control_period
description: where the bound stops holding as the control period grows
base: ../paper.yaml
engines: [mujoco, kinematic]
values:
  control_period: [0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1]
refine: 6          # bisection steps (on multiples of the timestep) between the last held and first broken T
