# docs/your_arm.md: the two-link reacher that gymnasium ships, unmodified
# (envs/mujoco/assets/reacher.xml: motors with gear 200, a fingertip body and no site,
# a target on two slide joints, RK4 at 10 ms, stepped by Euler: the split step has no RK4).
name: reacher
description: Adaptive PPC on gymnasium's reacher.xml, as shipped
model: package:gymnasium/envs/mujoco/assets/reacher.xml
end_effector: {body: fingertip}
joints: [joint0, joint1]
servo: {kv: 100, forcerange: [-200, 200]}   # velocity servos replace the two motors (their limit: gear 200 x ctrl 1)
hold: [target_x, target_y]  # the target stays where it is
task_axes: [x, y]
q0: [0.0, 1.8]              # [rad]
duration: 20.0
trajectory:
  name: paper_circle
  center: start             # the fingertip's start
  radius: 0.04
  rate: 1.0
  omega: 1.5707963267948966
controller:
  name: ppc
  kinematics: mjcf          # phi = (L1, L2) read from the model
  k: [1.0, 1.0]
  Gamma: [10.0, 10.0]
  phi_hat0: [0.07, 0.07]    # [m]; the model's 0.1 and 0.11
bounds:
  Delta: [0.01, 0.01]
