# ismc gains tuned by `trms tune case41_step_disturbance --law ismc --budget 480 --runs 8 --workers 2 --out config/controllers/tuned/ismc_case41_p20.yaml --quiet`
# (480 candidates x 8 perturbed runs of case41_step_disturbance, 100 s): objective ITAE + 0.01 * chattering_tv
# score (objective + penalties) 47.6 -> 0.1748; search bounds: config/tuning.yaml
/trms/controller:
  ros__parameters:
    ismc:
      pitch:
        a0: 31.6385
        a1: 33.4019
        a2: 2.39688
        eta: 1.47633
        zeta: 2.93787
        boundary: 0.0484778
      yaw:
        a0: 39.7714
        a1: 34.9525
        a2: 5.62985
        eta: 1.18154
        zeta: 15.5135
        boundary: 0.290619
