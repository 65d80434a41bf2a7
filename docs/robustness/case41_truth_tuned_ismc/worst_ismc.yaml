name: case41_step_disturbance-mc720-ismc
description: 'Monte Carlo run 720 (the worst for ismc) of `trms montecarlo case41_step_disturbance
  --law ismc --runs 1000 --seed 1 --workers 2 --gains config/controllers/tuned/ismc_case41_p20.yaml
  --out docs/robustness/case41_truth_tuned_ismc --quiet`: the drawn plant (perturbation),
  seed, noise and disturbances. trms sim and trms run reproduce it.'
duration: 15.0
rate_hz: 1000.0
seed: 675408138
plant:
  parameter_set: seed
  fidelity: seed
  counts_per_turn: 4096
  disturbances:
  - channel: d3a
    kind: impulse
    amplitude: 0.2
    t0: 5.0
  - channel: d3b
    kind: impulse
    amplitude: 0.2
    t0: 5.0
  perturbation:
    I1: 0.13860732600071585
    I2: 0.008674191898507377
    b1: -0.18395180854479307
    a2: 0.09931245725177495
    b2: 0.1014526838883627
    Mg: -0.0504443211487248
    B1psi: -0.14830957739591175
    B2psi: 0.0887273500883135
    B1phi: -0.06426765622881928
    B2phi: 0.15047241641035808
    Kgy: -0.10071145410975141
    K1: -0.1992337679941553
    K2: 0.19563242735444025
    T11: 0.08858304281401741
    T10: 0.10354242997029084
    T21: 0.11812572555256656
    T20: 0.06955345308114397
    Tp: -0.02398158143618026
    T0: -0.013221241530057604
    Kc: -0.15630570765921697
    H: 0.19851804269814827
  noise_std: 0.0005
reference:
  pitch:
  - kind: step
    t0: 0.0
    amplitude: 0.2
    prefilter: 3.0
  yaw:
  - kind: step
    t0: 0.0
    amplitude: 0.5
    prefilter: 3.0
controller:
  law: ismc
  source: truth
  decoupling: cancel
  model_fidelity: seed
  parameter_set: seed
  gains:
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
