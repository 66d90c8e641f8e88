# The paper's arm and path with the example package's controller: link lengths believed
# 10 % short and never corrected. Run after installing this directory (see README.md).
name: nominal_jacobian
description: Resolved-rate control with a fixed nominal Jacobian (example third-party controller)
model: ../../models/two_link.xml
site: end_effector
joints: [shoulder, elbow]
task_axes: [x, y]
q0: [0.135, 1.82]
duration: 3.0
engine: kinematic
trajectory:
  name: paper_circle
  center: [0.45, 0.45]
  radius: 0.1
  rate: 1.0
  omega: 3.141592653589793
controller:
  name: nominal_jacobian   # registered by this package's entry point
  kinematics: planar_two_link
  phi_nominal: [0.54, 0.36]
  K: [5.0, 5.0]
bounds:
  Delta: [0.02, 0.01]
