# docs/your_arm.md: the Universal Robots UR5e that robosuite ships, unmodified
# (models/assets/robots/ur5e/robot.xml: STL and OBJ meshes, torque motors, no site at the hand,
# gravity on, no armature: a light wrist under explicit Euler at 2 ms).
name: ur5e
description: Adaptive PPC (redundant) on robosuite's UR5e, as shipped
model: package:robosuite/models/assets/robots/ur5e/robot.xml
end_effector: {body: right_hand}
joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
servo:                      # velocity servos replace the torque motors, within the motors' limits
  kv: 2000
  forcerange: [[-150, 150], [-150, 150], [-150, 150], [-28, 28], [-28, 28], [-28, 28]]
physics: {integrator: implicitfast}   # the servo's damping kv on a 1e-4 kg m^2 wrist needs it implicit
task_axes: [x, y, z]
q0: [0.0, -1.2, 1.5, -1.9, -1.5708, 0.0]   # [rad]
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
  kinematics: mjcf          # phi = (L1-h2+h4, L2, L3, h5, h6), the base parameters
  k: [1.0, 1.0, 1.0]
  Gamma: [10.0, 10.0, 10.0, 10.0, 10.0]
  phi_hat0: [0.1, 0.35, 0.3, 0.08, 0.08]   # [m]; the model's 0.134, 0.425, 0.392, 0.1, 0.098
bounds:
  Delta: [0.02, 0.02, 0.02]
