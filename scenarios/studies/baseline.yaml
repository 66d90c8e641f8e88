# Study 4: fair baselines. On the paper's start (20 s, MuJoCo): constant gains kappa = c k
# matched to PPC by peak kappa, by effort int |u|^2 dt, by the feedback effort
# int |u - J^-1 xdot_d|^2 dt and by the peak feedback velocity max |kappa_i e_i|, and a scan
# of c. Over the draws, with camera noise 0.1 mm (kinematic engine, 10 s): the constant gain
# over a grid of c (P(break) against chatter and feedback effort, a Pareto front) and the
# laws as points.
# Run: ppc-mujoco study baseline --out DIR
# The kappa cap: every law caps its gain kappa_i at controller.kappa_max, 1/T by default
# (kernels/gain_law.py), a change to the paper's law (eq. 7 has no cap); the law
# ppc_no_kappa_cap (laws.yaml: kappa_max = 1e12 /s) runs the same draws without it.
# Every run stops at its first crossing: a broken run's figures end at that step.
study: baseline
description: constant gains matched to PPC by feedback measures, and the front of break rate against noise amplification
base: ../paper.yaml
duration: 2.0
population:                     # draws: phi_hat(0) uniform in the box, q0 = the paper's + a uniform offset, sensing seed = index
  n: 100                        # 100 draws (the machine's budget)
  seed: 1
  phi_hat0: [[0.1, 0.1], [1.0, 1.0]]   # [m] (true 0.6, 0.4)
  q0_spread: [0.02, 0.02]             # [rad]
  start_within: 0.9                   # starts with |e_i(0)| >= 0.9 Delta_i are redrawn
blocks:
  - kind: match
    name: match
    duration: 20.0
    matches: [peak_kappa, effort, feedback_effort, peak_kappa_e]
  - kind: tune                  # fair rivals: every law's gain per axis tuned by one rule, matched margin
    name: tuning                # (per axis the smallest gain 2^(j/32) that holds with at least ppc's margin on that axis,
    duration: 20.0              #  on the paper's start); laws.yaml's *_matched copy this block's table
    reference: ppc
    levels: [-32, 160]          # gains 0.5 .. 32, 2.2 % a level, every one scanned on each axis
    per_octave: 32
    laws:
      - {law: constant_gain_peak_kappa, key: controller.kappa, label: constant_gain_matched}
      - {law: bechlioulis_rovithakis, key: controller.k, label: bechlioulis_rovithakis_matched}
      - {law: funnel_controller, key: controller.k, label: funnel_controller_matched}
  - kind: points                # the same figures for every constant gain of the scan (no noise)
    name: gain_scan
    duration: 20.0
    runs:
      - {label: "constant gain 0.125", set: {controller.name: constant_gain, controller.kappa: [0.125, 0.125], controller.k: null}}
      - {label: "constant gain 0.25", set: {controller.name: constant_gain, controller.kappa: [0.25, 0.25], controller.k: null}}
      - {label: "constant gain 0.5", set: {controller.name: constant_gain, controller.kappa: [0.5, 0.5], controller.k: null}}
      - {label: "constant gain 1", set: {controller.name: constant_gain, controller.kappa: [1.0, 1.0], controller.k: null}}
      - {label: "constant gain 2", set: {controller.name: constant_gain, controller.kappa: [2.0, 2.0], controller.k: null}}
      - {label: "constant gain 4", set: {controller.name: constant_gain, controller.kappa: [4.0, 4.0], controller.k: null}}
      - {label: "constant gain 8", set: {controller.name: constant_gain, controller.kappa: [8.0, 8.0], controller.k: null}}
      - {label: "constant gain 16", set: {controller.name: constant_gain, controller.kappa: [16.0, 16.0], controller.k: null}}
      - {label: "constant gain 32", set: {controller.name: constant_gain, controller.kappa: [32.0, 32.0], controller.k: null}}
      - {label: "constant gain 64", set: {controller.name: constant_gain, controller.kappa: [64.0, 64.0], controller.k: null}}
  - kind: pareto
    name: pareto
    gains: [0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0]
    laws: [ppc, ppc_no_kappa_cap, funnel_controller, bechlioulis_rovithakis_k2, ppc_error_filter,
           constant_gain_matched, bechlioulis_rovithakis_matched, funnel_controller_matched]
    duration: 10.0
    set: {engine: kinematic, sensing.camera.noise: 0.0001}
