# Study 5: Monte Carlo over the initial estimate phi_hat(0) (uniform in the box) and q(0)
# (the paper's q0 plus a uniform offset per joint; starts outside the envelope, which the
# theorem excludes, are redrawn). 10 s runs (the transient is in the first seconds), MuJoCo.
# The same samples for PPC and for the constant gain matched to PPC's peak kappa (study 4).
# Run: ppc-mujoco study monte_carlo
study: monte_carlo
description: violation rate over initial estimates and joint angles, with a Wilson interval
base: ../paper.yaml
overrides:
  duration: 10.0
samples: 30
seed: 1
values:
  phi_hat0_box: [[0.1, 0.1], [1.0, 1.0]]     # [m] lower, upper
  q0_spread: [0.02, 0.02]                    # [rad] +- offset on q0
  controllers:
    - {label: ppc}
    - {label: constant_gain_peak_kappa, controller.name: constant_gain, controller.kappa: [4.109, 7.92], controller.k: null}
