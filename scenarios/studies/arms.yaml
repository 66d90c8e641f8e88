# Study 6: the other shipped arms, and the bound between samples.
# The spatial 3-DOF arm (scenarios/three_dof.yaml: 3 task axes, the controller estimates L2 and
# L3) and the redundant planar 3-link arm (scenarios/three_link_redundant.yaml: 3 joints on the
# paper's 2-D task, null-space joint-limit avoidance, L1..L3 estimated), each with a population
# of its own (phi_hat(0) uniform from 0.1 m to twice each true length, q0 = the arm's + a uniform
# offset of +-0.02 rad per joint): P(break) nominal (MuJoCo, 1 ms) and the first failure of the
# control period T (every T scanned from 1 ms, kinematic engine; the first 20 draws on the whole grid).
# The bound between samples: the loop judges the bound at the control instants only; under
# the kinematic engine q_dot = u is constant over a hold, so the motion between two instants is
# rebuilt exactly from a run's log (q linear in t, x_true = f(q) by the model's kinematics) and
# judged at 16 points a hold, for the paper's arm and both arms (apps/between_samples.py); under
# MuJoCo (T a multiple of the 1 ms timestep) the physics steps of a hold, which the loop steps but
# does not judge, replayed from each run's start with its recorded commands and judged.
# Run: ppc-mujoco study arms --out DIR
# The kappa cap: every law caps its gain kappa_i at controller.kappa_max, 1/T by default
# (kernels/gain_law.py), a change to the paper's law (eq. 7 has no cap); the law
# ppc_no_kappa_cap (laws.yaml: kappa_max = 1e12 /s) runs the same draws without it.
# Every run stops at its first crossing: a broken run's figures end at that step.
study: arms
description: the spatial and the redundant shipped arms, and the bound judged between the control instants
base: ../paper.yaml               # the paper's arm, for the between-samples block
duration: 10.0
population:                     # the paper's arm: the draws of the other studies
  n: 30
  seed: 1
  phi_hat0: [[0.1, 0.1], [1.0, 1.0]]   # [m] (true 0.6, 0.4)
  q0_spread: [0.02, 0.02]             # [rad]
  start_within: 0.9
blocks:
  - kind: rate
    name: three_dof_nominal
    base: ../three_dof.yaml
    population:               # 200 MuJoCo draws, as the paper arm's Monte Carlo
      n: 200
      seed: 1
      phi_hat0: [[0.1, 0.1], [1.0, 0.8]]   # [m] (true L2 0.5, L3 0.4)
      q0_spread: [0.02, 0.02, 0.02]       # [rad]
      start_within: 0.9
    duration: 3.0
    long_check: {draws: 20, duration: 20.0}
    laws: [ppc, ppc_no_kappa_cap]
  - kind: threshold
    name: three_dof_period
    base: ../three_dof.yaml
    population:                 # the same draws as three_dof_nominal
      n: 200
      seed: 1
      phi_hat0: [[0.1, 0.1], [1.0, 0.8]]   # [m] (true L2 0.5, L3 0.4)
      q0_spread: [0.02, 0.02, 0.02]       # [rad]
      start_within: 0.9
    knob: control_period
    levels: [1, 96]               # T = 1 .. 96 ms: this arm holds at 64 ms on most draws, breaks on all by 80
    whole_grid: 20                # the first 20 draws on every level; the others stop at their first failure
    long_check: {draws: 30, duration: 20.0}
    conditions:
      - {label: "ppc, kinematic engine", first: 100, set: {engine: kinematic}}
      - {label: "ppc, no κ cap", first: 30, set: {engine: kinematic, controller.kappa_max: 1.0e12}}
      - {label: "arm's own start, kinematic", start: paper, set: {engine: kinematic}}
    paired:
      - ["ppc, no κ cap", "ppc, kinematic engine"]
  - kind: rate
    name: redundant_nominal
    base: ../three_link_redundant.yaml
    population:
      n: 200
      seed: 1
      phi_hat0: [[0.1, 0.1, 0.1], [0.8, 0.7, 0.5]]   # [m] (true L1..L3 0.4, 0.35, 0.25)
      q0_spread: [0.02, 0.02, 0.02]                 # [rad]
      start_within: 0.9
    duration: 3.0
    long_check: {draws: 20, duration: 20.0}
    laws: [ppc, ppc_no_kappa_cap]
  - kind: threshold
    name: redundant_period
    base: ../three_link_redundant.yaml
    population:                 # the same draws as redundant_nominal
      n: 200
      seed: 1
      phi_hat0: [[0.1, 0.1, 0.1], [0.8, 0.7, 0.5]]   # [m] (true L1..L3 0.4, 0.35, 0.25)
      q0_spread: [0.02, 0.02, 0.02]                 # [rad]
      start_within: 0.9
    knob: control_period
    levels: [1, 64]               # T = 1 .. 64 ms, as the paper arm's study
    whole_grid: 20                # the first 20 draws on every level; the others stop at their first failure
    long_check: {draws: 30, duration: 20.0}
    conditions:
      - {label: "ppc, kinematic engine", first: 100, set: {engine: kinematic}}
      - {label: "ppc, no κ cap", first: 30, set: {engine: kinematic, controller.kappa_max: 1.0e12}}
      - {label: "arm's own start, kinematic", start: paper, set: {engine: kinematic}}
    paired:
      - ["ppc, no κ cap", "ppc, kinematic engine"]
  - kind: between
    name: paper_between
    levels: [5, 10, 20, 30, 40, 50]   # T [ms]
    samples: 16
    first: 30                     # 30 draws a level and arm (the machine's budget)
    set: {engine: kinematic}
  - kind: between
    name: three_dof_between
    base: ../three_dof.yaml
    population:                 # the same draws as three_dof_nominal
      n: 200
      seed: 1
      phi_hat0: [[0.1, 0.1], [1.0, 0.8]]   # [m] (true L2 0.5, L3 0.4)
      q0_spread: [0.02, 0.02, 0.02]       # [rad]
      start_within: 0.9
    levels: [5, 10, 20, 30, 40, 50, 70]
    samples: 16
    first: 30
    set: {engine: kinematic}
  - kind: between
    name: redundant_between
    base: ../three_link_redundant.yaml
    population:                 # the same draws as redundant_nominal
      n: 200
      seed: 1
      phi_hat0: [[0.1, 0.1, 0.1], [0.8, 0.7, 0.5]]   # [m] (true L1..L3 0.4, 0.35, 0.25)
      q0_spread: [0.02, 0.02, 0.02]                 # [rad]
      start_within: 0.9
    levels: [5, 10, 20, 30, 40, 50]
    samples: 16
    first: 30
    set: {engine: kinematic}
  # under MuJoCo (1 ms physics steps, T/1 ms of them a hold): the physics steps between the
  # instants replayed from each run's start with its recorded commands and judged
  - kind: between
    name: paper_between_mujoco
    levels: [5, 10, 20, 30, 40, 50]
    first: 20                     # 20 draws a level and arm (the machine's budget)
  - kind: between
    name: three_dof_between_mujoco
    base: ../three_dof.yaml
    population:                 # the same draws as three_dof_nominal
      n: 200
      seed: 1
      phi_hat0: [[0.1, 0.1], [1.0, 0.8]]   # [m] (true L2 0.5, L3 0.4)
      q0_spread: [0.02, 0.02, 0.02]       # [rad]
      start_within: 0.9
    levels: [5, 10, 20, 30, 40, 50, 70]
    first: 20
  - kind: between
    name: redundant_between_mujoco
    base: ../three_link_redundant.yaml
    population:                 # the same draws as redundant_nominal
      n: 200
      seed: 1
      phi_hat0: [[0.1, 0.1, 0.1], [0.8, 0.7, 0.5]]   # [m] (true L1..L3 0.4, 0.35, 0.25)
      q0_spread: [0.02, 0.02, 0.02]                 # [rad]
      start_within: 0.9
    levels: [5, 10, 20, 30, 40, 50]
    first: 20
