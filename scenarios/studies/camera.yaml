# Study 3: the camera measuring x. Per draw (start and noise seed) the first failure of the noise
# sigma* (10 um 2^(j/8), both axes) with 0, 2 and 4 ms of latency (latency combined with
# noise), over the seeds of the paper's own start, and the latency threshold (whole 1 ms
# steps, no noise); every law, robust modification and mitigation at one sigma and one
# latency. The bound is judged on the true error; the controller sees x measured. Under the
# ideal kinematic engine (sensing acts the same under both engines), paired with MuJoCo on
# the first draws (the machine's budget: every condition names how many it runs).
# Run: ppc-mujoco study camera --out DIR
# The kappa cap: every law caps its gain kappa_i at controller.kappa_max, 1/T by default
# (kernels/gain_law.py), a change to the paper's law (eq. 7 has no cap); the law
# ppc_no_kappa_cap (laws.yaml: kappa_max = 1e12 /s) runs the same draws without it.
# Every run stops at its first crossing: a broken run's figures end at that step.
study: camera
description: camera noise and latency, alone and together, as distributions over starts and seeds
base: ../paper.yaml
duration: 10.0                    # [s]: with 2 s runs 42 of 100 latency thresholds broke later
set: {engine: kinematic}
population:                     # draws: phi_hat(0) uniform in the box, q0 = the paper's + a uniform offset, sensing seed = index
  n: 1000
  seed: 1
  phi_hat0: [[0.1, 0.1], [1.0, 1.0]]   # [m] (true 0.6, 0.4)
  q0_spread: [0.02, 0.02]             # [rad]
  start_within: 0.9                   # starts with |e_i(0)| >= 0.9 Delta_i are redrawn
blocks:
  - kind: threshold
    name: noise
    knob: noise
    levels: [0, 64]               # sigma = 10 um .. 2.56 mm, every level scanned
    whole_grid: 10                # the first 10 draws of a condition on every level; the others stop at their first failure
    long_check: {draws: 20, duration: 20.0}    # the first 20 draws again at the level below their first failure for 20 s
    conditions:
      - {label: "no latency", first: 100}
      - {label: "no latency, MuJoCo (first 10 draws)", first: 10, set: {engine: mujoco}}
      - {label: "paper start, seeds", start: paper_seeds, first: 100}
      - {label: "latency 2 ms", first: 100, set: {sensing.camera.latency: 0.002}}
      - {label: "latency 4 ms", first: 100, set: {sensing.camera.latency: 0.004}}
    paired:
      - ["no latency, MuJoCo (first 10 draws)", "no latency"]
  - kind: threshold
    name: latency
    knob: latency
    levels: [0, 40]               # 0 .. 40 ms, every level scanned
    whole_grid: 20
    long_check: {draws: 20, duration: 20.0}
    conditions:
      - {label: ppc, first: 100}
      - {label: "ppc, no κ cap", first: 100, set: {controller.kappa_max: 1.0e12}}
      - {label: "ppc, MuJoCo (first 10 draws)", first: 10, set: {engine: mujoco}}
      - {label: paper start, start: paper}
      - {label: "paper start, MuJoCo", start: paper, set: {engine: mujoco}}
    paired:
      - ["ppc, MuJoCo (first 10 draws)", "ppc"]
      - ["ppc, no κ cap", "ppc"]
  - kind: rate
    name: camera_rates
    laws: [ppc, ppc_no_kappa_cap, constant_gain_peak_kappa, bechlioulis_rovithakis, bechlioulis_rovithakis_k2, funnel_controller, ppc_sigma_modification, ppc_dead_zone, ppc_normalised, ppc_projection, ppc_error_filter, ppc_freeze_near_pole, ppc_slow_near_pole, constant_gain_matched, bechlioulis_rovithakis_matched, funnel_controller_matched]
    at: [[noise, 39], [latency, 6]]   # sigma = 0.294 mm and 6 ms, near the old single-seed thresholds
    first: 300                    # 300 draws (the machine's budget)
    long_check: {draws: 20, duration: 20.0}
