# Beyond the paper (issue 7): a spatial arm whose kinematics is read from its MJCF.
# Base yaw, shoulder and elbow pitch track a 3D circle (eq. 27 in a tilted plane)
# inside |e_i| < 2 cm; the controller estimates the link lengths L2, L3 and reports
# the shoulder height h1 (along the base_yaw axis) as unidentifiable.
name: three_dof
description: Adaptive PPC on a spatial 3-DOF arm, kinematics from the MJCF, 3D circle
model: ../models/three_dof_arm.xml
site: end_effector
joints: [base_yaw, shoulder, elbow]
task_axes: [x, y, z]
q0: [0.3, -0.6, 1.4]        # [rad], x(0) ~ (0.6605, 0.2043, 0.2954) m
duration: 20.0
timestep: 0.001
control_period: 0.001
engine: mujoco
trajectory:
  name: circle3d           # center + 0.1 (1 - e^-t) (cos(pi t) a + sin(pi t) b)
  center: [0.66, 0.2, 0.3]
  normal: [0.3, 0.2, 1.0]
  start: [1.0, 0.0, 0.0]
  radius: 0.1
  rate: 1.0
  omega: 3.141592653589793
controller:
  name: ppc
  kinematics: mjcf         # f, J, W built from models/three_dof_arm.xml: phi = (L2, L3)
  k: [1.0, 1.0, 1.0]
  Gamma: [30.0, 30.0]
  phi_hat0: [0.3, 0.3]     # [m], true 0.5 and 0.4
bounds:
  Delta: [0.02, 0.02, 0.02]  # [m]
on_violation: continue
