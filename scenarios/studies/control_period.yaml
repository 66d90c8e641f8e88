# Study 1: the control period T (zero-order hold, explicit-Euler adaptation), per draw.
# Thresholds T* = the first T (whole 1 ms timesteps) at which the bound breaks, by integer
# bisection of every draw at once, for the paper's gains under both engines (paired: the same
# draws) and for other gains under the kinematic engine (sampling alone, and cheap: a step of
# T costs one law evaluation); the sampled-data bound of docs/sampled_data.md per draw;
# every law at one T under MuJoCo.
# Run: ppc-mujoco study control_period --out DIR
study: control_period
description: where the bound stops holding as the control period grows, as a distribution over starts
base: ../paper.yaml
duration: 3.0                     # [s]: at T = 10 ms every break of the exploratory 10 s runs came before 1.4 s
population:                     # draws: phi_hat(0) uniform in the box, q0 = the paper's + a uniform offset, sensing seed = index
  n: 1000
  seed: 1
  phi_hat0: [[0.1, 0.1], [1.0, 1.0]]   # [m] (true 0.6, 0.4)
  q0_spread: [0.02, 0.02]             # [rad]
  start_within: 0.9                   # starts with |e_i(0)| >= 0.9 Delta_i are redrawn
blocks:
  - kind: threshold
    name: period
    knob: control_period
    levels: [1, 64]               # T = 1 .. 64 ms
    duration: 5.0                 # at T of 30 ms and more some draws break late (up to 6.7 s seen): see the long check
    bound: true                   # the sampled-data bound per draw (docs/sampled_data.md)
    long_check: {draws: 100, duration: 20.0}   # the first 100 draws again at their last held T for 20 s
    conditions:
      - {label: "ppc, MuJoCo"}
      - {label: "ppc, kinematic engine", set: {engine: kinematic}}
      - {label: "paper start, MuJoCo", start: paper}
      - {label: "paper start, kinematic", start: paper, set: {engine: kinematic}}
      - {label: "Γ = 15, kinematic", set: {engine: kinematic, controller.Gamma: [15.0, 15.0]}}
      - {label: "Γ = 60, kinematic", set: {engine: kinematic, controller.Gamma: [60.0, 60.0]}}
      - {label: "k = 0.5, kinematic", set: {engine: kinematic, controller.k: [0.5, 0.5]}}
      - {label: "k = 2, kinematic", set: {engine: kinematic, controller.k: [2.0, 2.0]}}
  - kind: rate
    name: period_rates
    laws: [ppc, constant_gain_peak_kappa, bechlioulis_rovithakis, bechlioulis_rovithakis_k2, funnel_controller, ppc_sigma_modification, ppc_dead_zone, ppc_normalised, ppc_projection, ppc_error_filter, ppc_freeze_near_pole, ppc_slow_near_pole]
    at: [[control_period, 10]]    # T = 10 ms, the old single-start threshold (kinematic engine)
