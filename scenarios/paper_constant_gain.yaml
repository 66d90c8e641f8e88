# The paper's baseline (Fig. 1): the prescribed-performance gain turned off, kappa constant.
# Same arm, path, adaptation and bounds as paper.yaml; the bounds are only judged here.
name: paper_constant_gain
description: The same law and adaptation with constant kappa = diag(0.825, 0.825) (paper Fig. 1)
model: ../models/two_link.xml
site: end_effector
joints: [shoulder, elbow]
task_axes: [x, y]
q0: [0.135, 1.82]          # [rad], x(0) ~ (0.4446, 0.4516) m
duration: 20.0             # [s], not stated in the paper
timestep: 0.001            # physics [s]
control_period: 0.001      # [s], u held between control steps
engine: mujoco             # or kinematic (the paper's ideal q_dot = u)
trajectory:
  name: paper_circle       # eq. 27
  center: [0.45, 0.45]
  radius: 0.1
  rate: 1.0
  omega: 3.141592653589793
controller:
  name: constant_gain      # eq. 6 and 12 with kappa fixed
  kinematics: planar_two_link
  kappa: [0.825, 0.825]    # [1/s]
  Gamma: [30.0, 30.0]
  phi_hat0: [0.2, 0.2]     # [m], true lengths are 0.6 and 0.4
bounds:
  Delta: [0.02, 0.01]      # [m]
on_violation: continue
