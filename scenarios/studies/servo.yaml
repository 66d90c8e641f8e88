# Study 2: the velocity servo. kv of both joints scaled from the MJCF's (2000, 600) N m s/rad,
# then torque limits (forcerange +-limit on both servos) at the nominal kv. 20 s, 1 ms.
# Run: ppc-mujoco study servo
study: servo
description: servo stiffness kv and torque limits against steady error, estimate drift and the bound
base: ../paper.yaml
values:
  kv_nominal: [2000.0, 600.0]
  kv_scale: [1.0, 0.1, 0.01, 0.003, 0.001, 0.0003]
  torque_limit: [10.0, 3.0, 1.0, 0.3, 0.1]   # [N m]
refine: 4          # bisection steps (geometric) on the kv scale between held and broken
