# Study 3: the camera measuring x. Gaussian noise (seed 0, the same sigma on both axes)
# alone, then a latency alone (whole control steps of 1 ms). The controller sees
# x_measured; the bound is judged on the true error. 20 s runs. One seed per noise level:
# the noise threshold is that of seed 0 (another seed moves it a little).
# Run: ppc-mujoco study camera
study: camera
description: camera noise and latency; when the measured error reaches the barrier's pole
base: ../paper.yaml
overrides:
  sensing.seed: 0
values:
  noise: [0.0, 0.0001, 0.0002, 0.0005, 0.001, 0.002]     # [m]
  latency: [0.0, 0.002, 0.005, 0.01, 0.02, 0.05]         # [s]
refine: 5          # bisection steps on the noise (1 um) and on the latency (whole control steps)
