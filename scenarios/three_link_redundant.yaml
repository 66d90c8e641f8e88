# Beyond the paper (issue 7): a redundant arm. Three planar links track the paper's
# 2D path (eq. 27) inside the paper's bounds, u = J_hat^+ (xdot_d + kappa e) + (I - J_hat^+ J_hat) z,
# with z pushing every joint away from its MJCF joint limits (docs/redundant.md).
name: three_link_redundant
description: Adaptive PPC on a redundant planar 3-link arm with joint-limit avoidance in the null space
model: ../models/three_link.xml
site: end_effector
joints: [shoulder, elbow, wrist]
task_axes: [x, y]
q0: [-0.17, 1.2, 1.06]     # [rad], x(0) ~ (0.4501, 0.4500) m
duration: 20.0
timestep: 0.001
control_period: 0.001
engine: mujoco
trajectory:
  name: paper_circle       # eq. 27
  center: [0.45, 0.45]
  radius: 0.1
  rate: 1.0
  omega: 3.141592653589793
controller:
  name: ppc_redundant
  kinematics: mjcf         # phi = (L1, L2, L3) read from models/three_link.xml
  k: [1.0, 1.0]
  Gamma: [30.0, 30.0, 30.0]
  phi_hat0: [0.3, 0.3, 0.3]  # [m], true 0.4, 0.35, 0.25
  null_space: joint_limits
  null_gain: 0.5
bounds:
  Delta: [0.02, 0.01]      # [m], the paper's
on_violation: continue
