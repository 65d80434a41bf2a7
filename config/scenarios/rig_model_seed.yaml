name: rig_model_seed
description: >
  A lab starting from the paper: the same rig as rig_model_full (full-fidelity plant, Feedback
  33-949 parameters, encoder noise, case 4.3's steps and case 4.1's matched disturbance at
  t = 9 s), with the controller and the estimator on the paper's model (seed fidelity: no
  friction beyond the viscous, a static cross reaction; seed parameters). The gains below were
  tuned for this mismatch with trms tune (docs/robustness.md).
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
  model_fidelity: seed
  parameter_set: seed
  # gains tuned for this scenario by trms tune, with the command that made each (ismc from the
  # default gains, before this block existed; add --gains config/controllers/ismc.yaml to
  # repeat it now):
  #   ismc: trms tune rig_model_seed --law ismc --perturb 0.05 --runs 4 --budget 1200
  #     (score 859.3 -> 1.387)
  #   tsmc: trms tune rig_model_seed --law tsmc --integral --perturb 0.05 --runs 4 --budget 840
  #     --gains config/controllers/tuned/tsmc_rig_model_seed_start.yaml  (score 1.371 -> 1.371:
  #     the start, ISMC's set as TSMC's surface with beta = 1, stayed the best)
  gains:
    ismc:
      pitch: {a0: 33.3175, a1: 15.4788, a2: 2.65434, eta: 0.106259, zeta: 8.80008, boundary: 0.541082}
      yaw: {a0: 37.4519, a1: 39.4783, a2: 1.205, eta: 7.23749, zeta: 13.3153, boundary: 0.481154}
    tsmc:
      pitch: {c1: 15.4788, c2: 2.65434, beta: 1, gamma: 0.6, eps: 0.01, k: 0.106259, zeta: 8.80008, boundary: 0.541082, c0: 33.3175}
      yaw: {c1: 39.4783, c2: 1.205, beta: 1, gamma: 0.6, eps: 0.01, k: 7.23749, zeta: 13.3153, boundary: 0.481154, c0: 37.4519}
estimator:
  model_fidelity: seed
  parameter_set: seed
