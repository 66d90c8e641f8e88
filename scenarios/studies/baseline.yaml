# Study 4: the fair baseline. The PPC run of the paper against three constant gains of the
# same law and adaptation: the paper's kappa = 0.825, kappa matched to the PPC run's peak
# kappa (per axis), and kappa matched to its effort int |u|^2 dt (bisection).
# Run: ppc-mujoco study baseline      (one matched run: ppc-mujoco baseline scenarios/paper.yaml --match effort)
study: baseline
description: does the barrier buy anything over a constant gain of equal effort?
base: ../paper.yaml
values:
  paper_kappa: [0.825, 0.825]
