name: rig_model_full
description: >
  A rig that is not the paper's model, with a controller that knows it: the full-fidelity plant
  (Coulomb friction, the cross-reaction lag) on the Feedback 33-949 parameter set, and the
  controller and the estimator on the same full nominal model. Case 4.3's steps (0.2 rad pitch,
  0.5 rad yaw at t = 1 s) through a prefilter of w = 1.7 rad/s (the paper's case has 2: a
  gentler pitch step raises the main rotor, and with it the cross reaction the tail rotor must
  hold, within the tail's 2.5 V on more of the perturbed plants; docs/robustness.md), encoder
  noise, and case 4.1's matched disturbance (impulses of 0.2 on both rotor states) at t = 9 s,
  once the steps have settled. The gains below were tuned for this plant with trms tune (docs/robustness.md): the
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
  pitch: [{kind: step, t0: 1.0, amplitude: 0.2, prefilter: 1.7}]
  yaw: [{kind: step, t0: 1.0, amplitude: 0.5, prefilter: 1.7}]
controller:
  law: ismc
  source: truth
  decoupling: cancel
  model_fidelity: full
  parameter_set: feedback_33_949
  # gains tuned for this scenario by trms tune, with the commands that made each. A command
  # without --gains starts from what this block held then: the default gains for a first round
  # (before the block existed), the previous round's result after that. The rounds with
  # --runs 64 came with the prefilter's w = 1.7 (the first of them with w = 1.7 on pitch only):
  #   ismc: trms tune rig_model_full --law ismc --budget 480 --runs 8  (score 25.43 -> 0.5132),
  #     then trms tune rig_model_full --law ismc --budget 720 --runs 16 --seed 2  (0.7818 -> 0.7103),
  #     then trms tune rig_model_full --law ismc --budget 800 --runs 64 --seed 3 --workers 2
  #     (8.225 -> 7.931), then the same with --seed 4  (6.191 -> 6.155)
  #   tsmc: trms tune rig_model_full --law tsmc --integral --budget 560 --runs 8
  #     --gains config/controllers/tsmc.yaml  (score 347.8 -> 0.4596),
  #     then trms tune rig_model_full --law tsmc --integral --budget 840 --runs 16 --seed 2
  #     (1.198 -> 0.62), then trms tune rig_model_full --law tsmc --integral --budget 800
  #     --runs 64 --seed 3 --workers 2  (8.222 -> 7.951)
  #   smc: trms tune rig_model_full --law smc --integral --budget 480 --runs 8 --constraints
  #     settling_time,overshoot_pct,steady_state_error_pct,end_error_pct,u_max
  #     --gains config/controllers/smc.yaml  (score 499.5 -> 21.94; with w = 2)
  gains:
    ismc:
      pitch: {a0: 20.4967, a1: 22.022, a2: 5.54939, eta: 2.16328, zeta: 5.17041, boundary: 0.170174}
      yaw: {a0: 37.7016, a1: 38.7667, a2: 3.12109, eta: 3.53875, zeta: 16.8012, boundary: 0.280937}
    tsmc:
      pitch: {c1: 37.6054, c2: 2.74994, beta: 0.921805, gamma: 0.6, eps: 0.01, k: 1.99962, zeta: 2.65997, boundary: 0.398649, c0: 22.5048}
      yaw: {c1: 26.7111, c2: 2.86544, beta: 2.66529, gamma: 0.6, eps: 0.01, k: 0.471261, zeta: 17.1328, boundary: 0.0374053, c0: 37.0735}
    smc:
      pitch: {c1: 15.8364, c2: 1.40025, k: 0.708382, c0: 9.10012}
      yaw: {c1: 12.015, c2: 4.83475, k: 3.83782, c0: 5.99488}
estimator:
  model_fidelity: full
  parameter_set: feedback_33_949
