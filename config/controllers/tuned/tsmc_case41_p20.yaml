# tsmc gains tuned by `trms tune case41_step_disturbance --law tsmc --budget 480 --runs 8 --out config/controllers/tuned/tsmc_case41_p20.yaml --workers 2 --quiet`
# (480 candidates x 8 perturbed runs of case41_step_disturbance, 82 s): objective ITAE + 0.01 * chattering_tv
# score (objective + penalties) 401.9 -> 61.56; search bounds: config/tuning.yaml
/trms/controller:
  ros__parameters:
    tsmc:
      pitch:
        c1: 39.6021
        c2: 1.12452
        beta: 3.98267
        gamma: 0.6
        eps: 0.01
        k: 0.400035
        zeta: 0.26177
        boundary: 0.063015
        c0: 0.0
      yaw:
        c1: 38.8064
        c2: 2.66008
        beta: 2.66798
        gamma: 0.6
        eps: 0.01
        k: 4.19945
        zeta: 10.6634
        boundary: 0.150269
        c0: 0.0
