# tsmc gains tuned by `trms tune case41_step_disturbance --law tsmc --budget 480 --runs 8 --workers 2 --out config/controllers/tuned/tsmc_case41_p20.yaml --quiet`
# (480 candidates x 8 perturbed runs of case41_step_disturbance, 106 s): objective ITAE + 0.01 * chattering_tv
# score (objective + penalties) 401.9 -> 127.9; search bounds: config/tuning.yaml
/trms/controller:
  ros__parameters:
    tsmc:
      pitch:
        c1: 14.1651
        c2: 1.5311
        beta: 3.94993
        gamma: 0.6
        eps: 0.01
        k: 0.0888571
        zeta: 6.83124
        boundary: 0.0254459
      yaw:
        c1: 5.37241
        c2: 1.31808
        beta: 3.86592
        gamma: 0.6
        eps: 0.01
        k: 0.23856
        zeta: 10.9042
        boundary: 0.0349684
