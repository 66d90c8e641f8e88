# The paper's experiment (Razmgiri, Selim, Tatlicioglu), Figs. 2-5: the adaptive
# prescribed-performance controller on the planar two-link arm, MuJoCo in the loop.
name: paper
description: Adaptive PPC kinematic control of the two-link arm (paper Figs. 2-5)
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
  name: ppc                # eqs. 6, 7, 12
  kinematics: planar_two_link
  k: [1.0, 1.0]
  Gamma: [30.0, 30.0]
  phi_hat0: [0.2, 0.2]     # [m], true lengths are 0.6 and 0.4
bounds:
  Delta: [0.02, 0.01]      # [m]
on_violation: continue
