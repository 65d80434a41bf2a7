# ismc gains tuned by `trms tune case41_step_disturbance --law ismc --source observer --budget 480 --runs 8 --workers 2 --out config/controllers/tuned/ismc_case41_p20_observer.yaml --quiet`
# (480 candidates x 8 perturbed runs of case41_step_disturbance, 156 s): objective ITAE + 0.01 * chattering_tv
# score (objective + penalties) 6.286 -> 0.9712; search bounds: config/tuning.yaml
/trms/controller:
  ros__parameters:
    ismc:
      pitch:
        a0: 6.70269
        a1: 17.9601
        a2: 3.27694
        eta: 0.383593
        zeta: 3.28741
        boundary: 0.938861
      yaw:
        a0: 33.5258
        a1: 37.3079
        a2: 4.84884
        eta: 6.9759
        zeta: 9.5323
        boundary: 0.660235
