name: rig_model_full
description: >
  A rig that is not the paper's model, with a controller that knows it: the full-fidelity plant
  (Coulomb friction, the cross-reaction lag) on the Feedback 33-949 parameter set, and the
  controller and the estimator on the same full nominal model. Case 4.3's steps (0.2 rad pitch,
  0.5 rad yaw at t = 1 s through the prefilter, w = 2 rad/s), encoder noise, and case 4.1's
  matched disturbance (impulses of 0.2 on both rotor states) at t = 9 s, once the steps have
  settled. The gains below were tuned for this plant with trms tune (docs/robustness.md): the
  paper's form of SMC and TSMC leaves a yaw offset against the Coulomb friction, so both add
  the integral term c0 (docs/control.md section 9).
duration: 15.0
rate_hz: 1000
seed: 0
plant:
  parameter_set: feedback_33_949
  fidelity: full
  counts_per_turn: 4096
  noise_std: 0.0005
  disturbances:
    - {channel: d3a, kind: impulse, amplitude: 0.2, t0: 9.0}
    - {channel: d3b, kind: impulse, amplitude: 0.2, t0: 9.0}
reference:
  pitch: [{kind: step, t0: 1.0, amplitude: 0.2, prefilter: 2.0}]
  yaw: [{kind: step, t0: 1.0, amplitude: 0.5, prefilter: 2.0}]
controller:
  law: ismc
  source: truth
  decoupling: cancel
  model_fidelity: full
  parameter_set: feedback_33_949
  # gains tuned for this scenario by trms tune, with the commands that made each. A command
  # without --gains starts from what this block held then: the default gains for a first round
  # (before the block existed), the first round's result for a second:
  #   ismc: trms tune rig_model_full --law ismc --budget 480 --runs 8  (score 25.43 -> 0.5132),
  #     then trms tune rig_model_full --law ismc --budget 720 --runs 16 --seed 2  (0.7818 -> 0.7103)
  #   tsmc: trms tune rig_model_full --law tsmc --integral --budget 560 --runs 8
  #     --gains config/controllers/tsmc.yaml  (score 347.8 -> 0.4596),
  #     then trms tune rig_model_full --law tsmc --integral --budget 840 --runs 16 --seed 2
  #     (1.198 -> 0.62)
  #   smc: trms tune rig_model_full --law smc --integral --budget 480 --runs 8 --constraints
  #     settling_time,overshoot_pct,steady_state_error_pct,end_error_pct,u_max
  #     --gains config/controllers/smc.yaml  (score 499.5 -> 21.94)
  gains:
    ismc:
      pitch: {a0: 9.17398, a1: 26.163, a2: 3.00319, eta: 2.89066, zeta: 4.50659, boundary: 0.390232}
      yaw: {a0: 32.7498, a1: 38.4743, a2: 2.34961, eta: 0.685191, zeta: 12.3177, boundary: 0.325624}
    tsmc:
      pitch: {c1: 19.3221, c2: 1.91703, beta: 1.16444, gamma: 0.6, eps: 0.01, k: 2.62861, zeta: 1.01278, boundary: 0.0756787, c0: 8.47273}
      yaw: {c1: 39.5571, c2: 1.02084, beta: 3.41708, gamma: 0.6, eps: 0.01, k: 4.10413, zeta: 17.9694, boundary: 0.0787052, c0: 34.355}
    smc:
      pitch: {c1: 15.8364, c2: 1.40025, k: 0.708382, c0: 9.10012}
      yaw: {c1: 12.015, c2: 4.83475, k: 3.83782, c0: 5.99488}
estimator:
  model_fidelity: full
  parameter_set: feedback_33_949
