# yaml-language-server: $schema=scenario.schema.json
# A fault on purpose: the paper's controller and path on an arm whose velocity servos
# are far too soft (kv = 3 and 0.9 N m s/rad, models/two_link_soft.xml). The joints lag
# the command, the barrier gain saturates at kappa_max, and |e| leaves the envelope
# within the first second. With on_violation: stop the run ends there (exit 3) and the
# recording holds every step up to the crossing; with continue it runs on, the command
# stays finite (kappa capped, barrier ratio held below its pole) and every crossing and
# re-entry is an event. Uncomment phi_bounds to see the projection of paper footnote 1
# keep the estimates, and with them the error, in check.
name: soft_servo
description: The paper's PPC run with soft velocity servos; the bound is crossed
model: ../models/two_link_soft.xml
site: end_effector
joints: [shoulder, elbow]
task_axes: [x, y]
q0: [0.135, 1.82]          # [rad]
duration: 10.0             # [s]
timestep: 0.001            # physics [s]
control_period: 0.001      # [s]
engine: mujoco
trajectory:
  name: paper_circle       # eq. 27
  center: [0.45, 0.45]
  radius: 0.1
  rate: 1.0
  omega: 3.141592653589793
controller:
  name: ppc
  kinematics: planar_two_link
  k: [1.0, 1.0]
  Gamma: [30.0, 30.0]
  phi_hat0: [0.2, 0.2]     # [m], true lengths 0.6 and 0.4
  # phi_bounds: [[0.1, 0.1], [1.0, 1.0]]   # [lower, upper] [m]
  singular: stop           # or hold: keep the last command while |det J_hat| <= min_det
bounds:
  Delta: [0.02, 0.01]      # [m]
on_violation: stop         # or continue
