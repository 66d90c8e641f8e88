# The laws every study compares on the same draws: overrides of the paper's ppc block
# (scenarios/paper.yaml). The rivals and the robust modifications keep the paper's gains; the
# *_matched laws are the rivals with their gain per axis tuned by one rule (matched margin: per axis
# the smallest gain 2^(j/32) that holds with at least ppc's margin on that axis on the paper's
# start), copied from the baseline study's block tuning (recordings/studies/baseline_tuning.csv;
# tests/test_studies.py checks the copy).
# Every law caps its gain kappa_i at controller.kappa_max, 1/T by default (kernels/gain_law.py): a
# change to the paper's law, whose eq. 7 has no cap; ppc_no_kappa_cap lifts it.
ppc: {}                                        # the paper's law (eqs. 6, 7, 12), kappa capped at 1/T
ppc_no_kappa_cap:                              # the same without the cap (every law caps kappa at kappa_max, 1/T by default)
  controller.kappa_max: 1.0e12
constant_gain_peak_kappa:                      # same law and adaptation, kappa fixed at PPC's peak on the paper start
  controller.name: constant_gain
  controller.kappa: [4.109, 7.92]
  controller.k: null
bechlioulis_rovithakis:                        # log error transformation, k = 1 at e = 0 like ppc
  controller.name: bechlioulis_rovithakis
bechlioulis_rovithakis_k2:                     # the same with k = 2 (k = 1 leaves the paper's bound at T = 1 ms)
  controller.name: bechlioulis_rovithakis
  controller.k: [2.0, 2.0]
funnel_controller:                             # gain k b / (b - |e|)
  controller.name: funnel_controller
ppc_sigma_modification:                        # leak -0.03 Gamma (phi_hat - phi_hat(0)): 0.9 /s at Gamma = 30
  controller.sigma: 0.03
ppc_dead_zone:                                 # no adaptation on an axis while |e_i| < 5 % of its bound
  controller.dead_zone: 0.05
ppc_normalised:                                # Gamma / (1 + |W|^2)
  controller.normalise: true
ppc_projection:                                # phi_hat held in [0.05, 1.5] m per link
  controller.phi_bounds: [[0.05, 0.05], [1.5, 1.5]]
ppc_error_filter:                              # the law sees e low-passed with a 2 ms time constant
  controller.error_filter: 0.002
ppc_freeze_near_pole:                          # no adaptation at a step with some |e_i| >= 0.9 of its bound
  controller.freeze_near: 0.9
ppc_slow_near_pole:                            # the adaptation's gain limited to 10 /s (peak kappa of the paper run: 7.9)
  controller.adaptation_gain_max: 10.0
constant_gain_matched:                         # constant_gain_peak_kappa tuned: kappa = 2^(50/32), 2^(91/32) (block tuning)
  controller.name: constant_gain
  controller.kappa: [2.9536522918789987, 7.178836300012429]
  controller.k: null
bechlioulis_rovithakis_matched:                # bechlioulis_rovithakis tuned: k = 2^(26/32), 2^(66/32) (block tuning)
  controller.name: bechlioulis_rovithakis
  controller.k: [1.7562521603732995, 4.177095129709655]
funnel_controller_matched:                     # funnel_controller tuned: k = 2^(-15/32), 2^(-2/32) (block tuning)
  controller.name: funnel_controller
  controller.k: [0.7225904034885233, 0.9576032806985737]
