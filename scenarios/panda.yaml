# docs/your_arm.md: the Franka Emika Panda that robosuite ships, unmodified
# (models/assets/robots/panda/robot.xml: 58 STL/OBJ meshes of 38 MB, collision and visual geoms,
# torque motors, no site at the hand, gravity on; seven joints: a redundant arm with joint limits).
name: panda
description: Adaptive PPC (redundant, joint-limit null space) on robosuite's Panda, as shipped
model: package:robosuite/models/assets/robots/panda/robot.xml
end_effector: {body: right_hand}
joints: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]
servo:                      # velocity servos replace the torque motors, within the motors' limits
  kv: 2000
  forcerange: [[-80, 80], [-80, 80], [-80, 80], [-80, 80], [-80, 80], [-12, 12], [-12, 12]]
physics: {integrator: implicitfast}   # the servo's damping kv on the light distal links needs it implicit
task_axes: [x, y, z]
q0: [0.0, 0.19635, 0.0, -2.618, 0.0, 2.9416, 0.7854]   # [rad], robosuite's own start pose for the Panda
duration: 10.0
trajectory:
  name: circle3d
  center: start
  normal: [0.0, 0.0, 1.0]
  radius: 0.05
  rate: 1.0
  omega: 1.0
controller:
  name: ppc_redundant
  kinematics: mjcf          # phi = (L2, L3, L4, L6, h7) read from the model
  k: [1.0, 1.0, 1.0]
  Gamma: [10.0, 10.0, 10.0, 10.0, 10.0]
  phi_hat0: [0.25, 0.06, 0.3, 0.06, 0.08]   # [m]; the model's 0.316, 0.0825, 0.3928, 0.088, 0.1065
  null_space: joint_limits
  null_gain: 0.5
bounds:
  Delta: [0.02, 0.02, 0.02]
