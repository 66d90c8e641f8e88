# Study 2: the velocity servo. Per draw the first failure of the servo gain kv* (both gains scaled by
# 2^(-j/8) from the MJCF's (2000, 600) N m s/rad) and the torque-limit threshold tau*
# (forcerange +-10 N m 2^(-(j-1)/4), none at j = 0), against the peak of the force that
# acts (tau_acting) without a limit; the paper's start at a few kv (20 s: steady error,
# drift, forces); the laws at one kv and at one limit.
# Run: ppc-mujoco study servo --out DIR
# The kappa cap: every law caps its gain kappa_i at controller.kappa_max, 1/T by default
# (kernels/gain_law.py), a change to the paper's law (eq. 7 has no cap); the law
# ppc_no_kappa_cap (laws.yaml: kappa_max = 1e12 /s) runs the same draws without it.
# Every run stops at its first crossing: a broken run's figures end at that step.
study: servo
description: servo stiffness and torque limits, judged on the force that acts over a step
base: ../paper.yaml
duration: 2.0
population:                     # draws: phi_hat(0) uniform in the box, q0 = the paper's + a uniform offset, sensing seed = index
  n: 1000
  seed: 1
  phi_hat0: [[0.1, 0.1], [1.0, 1.0]]   # [m] (true 0.6, 0.4)
  q0_spread: [0.02, 0.02]             # [rad]
  start_within: 0.9                   # starts with |e_i(0)| >= 0.9 Delta_i are redrawn
blocks:
  - kind: threshold
    name: kv
    knob: kv
    levels: [0, 128]              # kv scale 1 .. 2^-16, every level scanned
    whole_grid: 5                 # the first 5 draws on every level; the others stop at their first failure
    duration: 10.0                # soft servos break late: with 4 s runs 24 of 100 thresholds broke later
    long_check: {draws: 10, duration: 20.0}    # the first 10 draws again at the level below their first failure for 20 s
    conditions:
      - {label: ppc, first: 10}   # 10 draws: 10 s MuJoCo runs on up to 129 levels are the costliest scans
      - {label: paper start, start: paper}
  - kind: threshold
    name: torque
    knob: torque
    levels: [0, 24]               # no limit, 10 N m .. 0.19 N m, every level scanned
    whole_grid: 10
    duration: 8.0                 # a torque limit bites once the circle reaches full speed: breaks at 3.7-7.8 s seen
    long_check: {draws: 10, duration: 20.0}    # the first 10 draws again at the level below their first failure for 20 s
    conditions:
      - {label: ppc, first: 20}
      - {label: paper start, start: paper}
  - kind: points
    name: kv_points
    duration: 20.0
    runs:
      - {label: "kv 1", set: {physics.kv: [2000.0, 600.0]}}
      - {label: "kv 0.1", set: {physics.kv: [200.0, 60.0]}}
      - {label: "kv 0.01", set: {physics.kv: [20.0, 6.0]}}
      - {label: "kv 0.003", set: {physics.kv: [6.0, 1.8]}}
      - {label: "kv 0.0025", set: {physics.kv: [5.0, 1.5]}}
      - {label: "ideal engine", set: {engine: kinematic}}
      - {label: "tau_max 1", set: {physics.forcerange: [-1.0, 1.0]}}
      - {label: "tau_max 0.3", set: {physics.forcerange: [-0.3, 0.3]}}
  - kind: rate
    name: kv_rates
    laws: [ppc, ppc_no_kappa_cap, constant_gain_peak_kappa, bechlioulis_rovithakis_k2, funnel_controller, ppc_normalised, ppc_projection,
           ppc_error_filter, ppc_freeze_near_pole, ppc_slow_near_pole, constant_gain_matched, bechlioulis_rovithakis_matched, funnel_controller_matched]
    duration: 10.0
    first: 40                     # 40 draws: MuJoCo runs of 10 s are the costliest of the studies
    at: [[kv, 70]]                # kv scale 0.0023, the old single-start threshold
  - kind: rate
    name: torque_rates
    laws: [ppc, ppc_no_kappa_cap, constant_gain_peak_kappa, bechlioulis_rovithakis_k2, funnel_controller,
           constant_gain_matched, bechlioulis_rovithakis_matched, funnel_controller_matched]
    duration: 8.0
    first: 40
    at: [[torque, 17]]            # +-0.625 N m
