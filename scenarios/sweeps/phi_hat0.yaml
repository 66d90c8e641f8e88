# Monte Carlo over the initial estimate phi_hat(0) for the paper's experiment (Figs. 2-5):
# does the prescribed-performance bound hold whatever the starting link-length guess?
name: sweep_phi_hat0
description: paper.yaml with phi_hat(0) drawn uniformly in [0.1, 1.0]^2 m, 1000 runs
base: ../paper.yaml
seed: 1
n: 1000
vary:
  controller.phi_hat0: uniform([0.1, 0.1], [1.0, 1.0])   # [m], true (0.6, 0.4)
batch: 100                # runs in flight; rows are saved a batch at a time
