# sta gains tuned by `trms tune case41_step_disturbance --law sta --budget 320 --runs 8 --workers 2 --out config/controllers/tuned/sta_case41_p20.yaml --quiet`
# (320 candidates x 8 perturbed runs of case41_step_disturbance, 88 s): objective ITAE + 0.01 * chattering_tv
# score (objective + penalties) 426.4 -> 207.8; search bounds: config/tuning.yaml
/trms/controller:
  ros__parameters:
    sta:
      pitch:
        c1: 15.5132
        c2: 1.12856
        alpha: 0.700614
        beta: 0.227325
      yaw:
        c1: 15.5589
        c2: 1.7579
        alpha: 3.66773
        beta: 0.386205
