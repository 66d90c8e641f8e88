# Study 5: Monte Carlo over the start (phi_hat(0), q0) for every law, the nominal scenario
# (MuJoCo, 1 ms, no sensing): P(break) with its Wilson interval, first crossings, margins.
# Run: ppc-mujoco study monte_carlo --out DIR
# The kappa cap: every law caps its gain kappa_i at controller.kappa_max, 1/T by default
# (kernels/gain_law.py), a change to the paper's law (eq. 7 has no cap); the law
# ppc_no_kappa_cap (laws.yaml: kappa_max = 1e12 /s) runs the same draws without it.
# Every run stops at its first crossing: a broken run's figures end at that step.
study: monte_carlo
description: break rate over initial estimates and joint angles for every law
base: ../paper.yaml
duration: 3.0                     # every constant-gain break of the exploratory 10 s runs came before 1 s
population:                     # draws: phi_hat(0) uniform in the box, q0 = the paper's + a uniform offset, sensing seed = index
  n: 200                        # 200 draws of MuJoCo runs (the machine's budget; the kinematic studies run more)
  seed: 1
  phi_hat0: [[0.1, 0.1], [1.0, 1.0]]   # [m] (true 0.6, 0.4)
  q0_spread: [0.02, 0.02]             # [rad]
  start_within: 0.9                   # starts with |e_i(0)| >= 0.9 Delta_i are redrawn
blocks:
  - kind: rate
    name: nominal
    long_check: {draws: 20, duration: 20.0}    # the first 20 draws that held, again for the paper's 20 s
    laws: [ppc, ppc_no_kappa_cap, constant_gain_peak_kappa, bechlioulis_rovithakis, bechlioulis_rovithakis_k2, funnel_controller, ppc_sigma_modification, ppc_dead_zone, ppc_normalised, ppc_projection, ppc_error_filter, ppc_freeze_near_pole, ppc_slow_near_pole, constant_gain_matched, bechlioulis_rovithakis_matched, funnel_controller_matched]
