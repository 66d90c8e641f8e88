# Study 7: sensitivity of the nominal guarantee and of the control-period threshold to the
# bound Delta, the path's angular rate omega, Gamma, k, the box of phi_hat(0) and the start
# rule (start_within), one knob at a time from the paper's values; and one combined realistic
# condition (period, camera latency and noise, a soft servo and a torque limit together) for
# every law.
# * the nominal guarantee (MuJoCo, 1 ms, no sensing, as monte_carlo's nominal block, whose
#   ppc row over the first 200 draws is the reference: 0 breaks): a rate block per knob value,
#   the two values that break it again under the kinematic engine (the 1 ms step alone);
# * the period's first failure (kinematic engine, T = 1..64 ms, as control_period's period
#   block, whose conditions "ppc, kinematic engine", "Γ = 15", "Γ = 60", "k = 0.5", "k = 2"
#   are the reference and the gains' values; not repeated here): a condition per knob value.
# A block or condition with a population of its own (another box, another start rule: the
# study's otherwise) or whose set moves the bound draws its starts again (each draw from its
# own generator, the start rule judged on its own bound): Delta, box and start rule values run
# other starts than the reference (compare them unpaired); omega, Gamma and k run the very same
# starts (x_d(0) does not depend on omega).
# Run: ppc-mujoco study sensitivity --out DIR
# The kappa cap: every law caps its gain kappa_i at controller.kappa_max, 1/T by default
# (kernels/gain_law.py), a change to the paper's law (eq. 7 has no cap); the law
# ppc_no_kappa_cap (laws.yaml: kappa_max = 1e12 /s) runs the same draws without it.
# Every run stops at its first crossing: a broken run's figures end at that step.
# Sizes: the whole study regenerates in under 10 min of CPU on the loaded team machine (2
# cores shared by 4-5 engineers; these sizes: 25437 runs, 150 s of CPU, 4.7 min of wall
# clock): 200 draws a nominal knob value (18 x 220 runs with the long checks, as monte_carlo's
# 200), 50 draws a period condition (each up to its first failure, about 40 levels; the
# first 10 on all 64), 100 draws a law in the combined condition (1300 runs of 10 s).
study: sensitivity
description: the nominal guarantee and the period threshold against Delta, omega, Gamma, k, the phi_hat(0) box and the start rule; one combined realistic condition
base: ../paper.yaml
duration: 3.0                     # [s]: the nominal blocks, as monte_carlo (no ppc break after 3 s in its 20 s long check)
population:                     # draws: phi_hat(0) uniform in the box, q0 = the paper's + a uniform offset, sensing seed = index
  n: 200
  seed: 1
  phi_hat0: [[0.1, 0.1], [1.0, 1.0]]   # [m] (true 0.6, 0.4)
  q0_spread: [0.02, 0.02]             # [rad]
  start_within: 0.9                   # starts with |e_i(0)| >= 0.9 Delta_i are redrawn
blocks:
  # -- the nominal guarantee: ppc on MuJoCo at 1 ms, one knob moved -----------------------
  - {kind: rate, name: delta_quarter, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {bounds.Delta: [0.005, 0.0025]}}
  - {kind: rate, name: delta_half, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {bounds.Delta: [0.01, 0.005]}}
  - {kind: rate, name: delta_double, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {bounds.Delta: [0.04, 0.02]}}
  - {kind: rate, name: omega_double, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {trajectory.omega: 6.283185307179586}}
  - {kind: rate, name: omega_quadruple, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {trajectory.omega: 12.566370614359172}}
  - {kind: rate, name: omega_octuple, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {trajectory.omega: 25.132741228718345}}
  - {kind: rate, name: delta_quarter_kinematic, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {engine: kinematic, bounds.Delta: [0.005, 0.0025]}}   # the 1 ms step alone, no servo
  - {kind: rate, name: omega_octuple_kinematic, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {engine: kinematic, trajectory.omega: 25.132741228718345}}
  - {kind: rate, name: gamma_15, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {controller.Gamma: [15.0, 15.0]}}
  - {kind: rate, name: gamma_60, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {controller.Gamma: [60.0, 60.0]}}
  - {kind: rate, name: gamma_120, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {controller.Gamma: [120.0, 120.0]}}
  - {kind: rate, name: k_quarter, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {controller.k: [0.25, 0.25]}}
  - {kind: rate, name: k_half, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {controller.k: [0.5, 0.5]}}
  - {kind: rate, name: k_double, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, set: {controller.k: [2.0, 2.0]}}
  - {kind: rate, name: box_narrow, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, population: {n: 200, seed: 1, phi_hat0: [[0.45, 0.3], [0.75, 0.5]], q0_spread: [0.02, 0.02], start_within: 0.9}}   # true +-25 %
  - {kind: rate, name: box_wide, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, population: {n: 200, seed: 1, phi_hat0: [[0.05, 0.05], [1.5, 1.5]], q0_spread: [0.02, 0.02], start_within: 0.9}}
  - {kind: rate, name: start_half, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, population: {n: 200, seed: 1, phi_hat0: [[0.1, 0.1], [1.0, 1.0]], q0_spread: [0.02, 0.02], start_within: 0.5}}
  - {kind: rate, name: start_edge, laws: [ppc], first: 200, long_check: {draws: 20, duration: 20.0}, population: {n: 200, seed: 1, phi_hat0: [[0.1, 0.1], [1.0, 1.0]], q0_spread: [0.02, 0.02], start_within: 0.99}}
  # -- the period's first failure: kinematic engine, T = 1..64 ms, one knob moved ------------
  - kind: threshold
    name: period
    knob: control_period
    levels: [1, 64]               # T = 1 .. 64 ms, every one scanned
    duration: 10.0                # as control_period
    whole_grid: 10                # the first 10 draws of a condition on every level; the others stop at their first failure
    long_check: {draws: 20, duration: 20.0}    # the first 20 draws again at the T below their first failure for 20 s
    conditions:
      - {label: "ppc (control_period's reference)", first: 50, set: {engine: kinematic}}
      - {label: "Δ / 2", first: 50, set: {engine: kinematic, bounds.Delta: [0.01, 0.005]}}
      - {label: "Δ × 2", first: 50, set: {engine: kinematic, bounds.Delta: [0.04, 0.02]}}
      - {label: "ω / 2", first: 50, set: {engine: kinematic, trajectory.omega: 1.5707963267948966}}
      - {label: "ω × 2", first: 50, set: {engine: kinematic, trajectory.omega: 6.283185307179586}}
      - {label: "box true ± 25 %", first: 50, set: {engine: kinematic}, population: {n: 200, seed: 1, phi_hat0: [[0.45, 0.3], [0.75, 0.5]], q0_spread: [0.02, 0.02], start_within: 0.9}}
      - {label: "box [0.05, 1.5] m", first: 50, set: {engine: kinematic}, population: {n: 200, seed: 1, phi_hat0: [[0.05, 0.05], [1.5, 1.5]], q0_spread: [0.02, 0.02], start_within: 0.9}}
      - {label: "start within 0.5 Δ", first: 50, set: {engine: kinematic}, population: {n: 200, seed: 1, phi_hat0: [[0.1, 0.1], [1.0, 1.0]], q0_spread: [0.02, 0.02], start_within: 0.5}}
      - {label: "start within 0.99 Δ", first: 50, set: {engine: kinematic}, population: {n: 200, seed: 1, phi_hat0: [[0.1, 0.1], [1.0, 1.0]], q0_spread: [0.02, 0.02], start_within: 0.99}}
    paired:                       # the same starts (omega does not move x_d(0)): a sign test of the first failures
      - ["ω / 2", "ppc (control_period's reference)"]
      - ["ω × 2", "ppc (control_period's reference)"]
  # -- one combined realistic condition, every law on the same draws (MuJoCo) ----------------
  - kind: rate
    name: combined
    laws: [ppc, ppc_no_kappa_cap, constant_gain_peak_kappa, bechlioulis_rovithakis, bechlioulis_rovithakis_k2, funnel_controller, ppc_sigma_modification, ppc_dead_zone, ppc_normalised, ppc_projection, ppc_error_filter, ppc_freeze_near_pole, ppc_slow_near_pole]
    duration: 10.0                # as the camera and control_period studies: breaks under sampling come up to 8 s
    first: 100
    long_check: {draws: 20, duration: 20.0}    # the first 20 draws that held, again for 20 s
    set:
      control_period: 0.003       # 3 ms: below the 5 % quantile of the period's first failure (MuJoCo 5 ms, kinematic 7 ms)
      sensing.camera.latency: 0.003   # one 3 ms frame: at the 5 % quantile of the latency's first failure on MuJoCo (3 ms)
      sensing.camera.noise: 0.0001    # 0.1 mm: half the 5 % quantile of the noise's first failure (0.226 mm kinematic, 0.208 mm on MuJoCo's 10 draws), baseline's Pareto noise
      physics.kv: [125.0, 37.5]       # kv / 16: a soft servo, 10 times the 95 % quantile of kv's first failure (0.0066)
      physics.forcerange: [-2.0, 2.0] # +-2 N m: above the 95 % quantile of the torque limit's first failure (1.49 N m)
  # -- each part of the combined condition alone (ppc, the same draws): is the whole worse than its parts?
  - {kind: rate, name: combined_period, laws: [ppc], duration: 10.0, first: 100, set: {control_period: 0.003}}
  - {kind: rate, name: combined_latency, laws: [ppc], duration: 10.0, first: 100, set: {sensing.camera.latency: 0.003}}
  - {kind: rate, name: combined_noise, laws: [ppc], duration: 10.0, first: 100, set: {sensing.camera.noise: 0.0001}}
  - {kind: rate, name: combined_kv, laws: [ppc], duration: 10.0, first: 100, set: {physics.kv: [125.0, 37.5]}}
  - {kind: rate, name: combined_torque, laws: [ppc], duration: 10.0, first: 100, set: {physics.forcerange: [-2.0, 2.0]}}
