# docs/your_arm.md: the Kinova Jaco arm that dm_control ships, unmodified
# (third_party/kinova/jaco_arm.xml: an <include> of common.xml, STL meshes in meshes_decimated/,
# six hinges with no actuator, a wrist site; nine offsets of which J can tell five combinations apart).
name: jaco_arm
description: Adaptive PPC (redundant) on dm_control's Kinova Jaco arm, as shipped
model: package:dm_control/third_party/kinova/jaco_arm.xml
end_effector: {site: wristsite}
joints: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]
servo: {kv: 100}            # the model has no actuators: a velocity servo at each joint
task_axes: [x, y, z]
q0: [0.0, 3.0, 1.5, 0.5, 0.5, 0.0]   # [rad], inside joint_2's and joint_3's limits
duration: 10.0
trajectory:
  name: circle3d
  center: start             # the wrist site's start
  normal: [0.0, 0.0, 1.0]
  radius: 0.05
  rate: 1.0
  omega: 1.0
controller:
  name: ppc_redundant
  kinematics: mjcf          # phi = (L1-h3, L2, L3+h4+0.5*h5, L4+0.866026*h5, L5), the base parameters
  k: [1.0, 1.0, 1.0]
  Gamma: [10.0, 10.0, 10.0, 10.0, 10.0]
  phi_hat0: [0.1, 0.3, 0.1, 0.1, 0.03]   # [m]; the model's -0.0098, 0.41, 0.3035, 0.0926, 0.037
bounds:
  Delta: [0.02, 0.02, 0.02]
