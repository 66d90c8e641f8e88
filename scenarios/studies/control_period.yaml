# Study 1: the control period T (zero-order hold, explicit-Euler adaptation), per draw.
# First failures T* = the smallest T (whole 1 ms timesteps) at which the bound breaks, every T
# of 1..64 ms scanned for every draw (breaking is not monotone in T): over the starts under the ideal kinematic engine (sampling
# alone: a step of T costs one law evaluation, so 10 s runs of 1000 draws are cheap), paired
# with MuJoCo on the first draws; the paper's own start under both engines; other gains;
# the sampled-data bound of docs/sampled_data.md per draw; every law at T = 10 ms.
# Run: ppc-mujoco study control_period --out DIR
# The kappa cap: every law caps its gain kappa_i at controller.kappa_max, 1/T by default
# (kernels/gain_law.py), a change to the paper's law (eq. 7 has no cap); the law
# ppc_no_kappa_cap (laws.yaml: kappa_max = 1e12 /s) runs the same draws without it.
# Every run stops at its first crossing: a broken run's figures end at that step.
study: control_period
description: where the bound stops holding as the control period grows, as a distribution over starts
base: ../paper.yaml
duration: 10.0                    # [s]: at T of 40 ms and more draws break when the circle is at full speed (3-4 s)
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
    levels: [1, 64]               # T = 1 .. 64 ms, every one scanned, every draw on the whole grid
    bound: true                   # the sampled-data bound per draw (docs/sampled_data.md)
    long_check: {draws: 30, duration: 20.0}    # the first 30 draws again at the T below their first failure for 20 s
    conditions:
      - {label: "ppc, kinematic engine", first: 300, set: {engine: kinematic}}    # 300 draws: the cheapest (kinematic) scans first
      - {label: "ppc, no κ cap", first: 300, set: {engine: kinematic, controller.kappa_max: 1.0e12}}
      - {label: "ppc, MuJoCo (first 10 draws)", first: 10}
      - {label: "paper start, MuJoCo", start: paper}
      - {label: "paper start, kinematic", start: paper, set: {engine: kinematic}}
      - {label: "Γ = 15", first: 100, set: {engine: kinematic, controller.Gamma: [15.0, 15.0]}}
      - {label: "Γ = 60", first: 100, set: {engine: kinematic, controller.Gamma: [60.0, 60.0]}}
      - {label: "k = 0.5", first: 100, set: {engine: kinematic, controller.k: [0.5, 0.5]}}
      - {label: "k = 2", first: 100, set: {engine: kinematic, controller.k: [2.0, 2.0]}}
    paired:
      - ["ppc, MuJoCo (first 10 draws)", "ppc, kinematic engine"]
      - ["ppc, no κ cap", "ppc, kinematic engine"]
  - kind: rate
    name: period_rates
    laws: [ppc, ppc_no_kappa_cap, constant_gain_peak_kappa, bechlioulis_rovithakis, bechlioulis_rovithakis_k2, funnel_controller, ppc_sigma_modification, ppc_dead_zone, ppc_normalised, ppc_projection, ppc_error_filter, ppc_freeze_near_pole, ppc_slow_near_pole, constant_gain_matched, bechlioulis_rovithakis_matched, funnel_controller_matched]
    set: {engine: kinematic}
    at: [[control_period, 10]]    # T = 10 ms, the old single-start threshold (kinematic engine)
    first: 1000                   # 1000 draws: runs at T = 10 ms under the kinematic engine are the cheapest
    long_check: {draws: 30, duration: 20.0}
