# Beyond the paper (issue 7): time-varying, asymmetric performance bounds.
# The paper's arm and path, started 5 cm off the path; the funnel
#   rho_i(t) = (rho0_i - rho_inf_i) e^(-l_i t) + rho_inf_i,   -lower_i rho_i < e_i < rho_i
# shrinks from a loose start (6 cm, 8 cm) to a steady 5 mm, and e2 (which starts
# high) may undershoot by at most half of its bound. Derivation: docs/funnel.md.
name: funnel
description: Adaptive PPC inside a shrinking asymmetric funnel (Bechlioulis-Rovithakis performance functions)
model: ../models/two_link.xml
site: end_effector
joints: [shoulder, elbow]
task_axes: [x, y]
q0: [0.05, 1.9]            # [rad], e(0) ~ (-0.0012, 0.0484) m
duration: 15.0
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
  name: ppc                # eq. 7 with Delta -> rho(t), plus the rho_dot/rho term
  kinematics: planar_two_link
  k: [1.0, 1.0]
  Gamma: [30.0, 30.0]
  phi_hat0: [0.2, 0.2]     # [m], true 0.6 and 0.4
bounds:
  rho0: [0.06, 0.08]       # [m] at t = 0
  rho_inf: [0.005, 0.005]  # [m] steady state
  l: [0.4, 0.4]            # [1/s]
  lower: [1.0, 0.5]        # -lower_i rho_i < e_i
on_violation: continue
