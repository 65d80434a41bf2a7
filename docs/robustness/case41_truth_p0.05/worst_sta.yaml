name: case41_step_disturbance-mc266-sta
description: 'Monte Carlo run 266 (the worst for sta) of `trms montecarlo case41_step_disturbance
  --law smc --law ismc --law tsmc --law sta --runs 300 --perturb 0.05 --workers 2
  --out docs/robustness/case41_truth_p0.05 --quiet`: the drawn plant (perturbation),
  seed, noise and disturbances. trms sim and trms run reproduce it.'
duration: 15.0
rate_hz: 1000.0
seed: 442665717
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
    I1: -0.009462789418685412
    I2: 0.04464859899630408
    b1: 0.04911438691831964
    a2: 0.03933702681154838
    b2: -0.041893507056732296
    Mg: -0.042369108237773935
    B1psi: 0.03409405046686942
    B2psi: 0.029320462468482633
    B1phi: -0.04430221091266376
    B2phi: -0.043028644110520986
    Kgy: 0.030716049372959242
    K1: -0.018567047858230226
    K2: -0.013846805741840232
    T11: -0.01091916841130404
    T10: -0.04799438655747702
    T21: 0.004641472052243502
    T20: -0.03836829728398791
    Tp: 0.014561695906019356
    T0: -0.040356897480958324
    Kc: 0.04568535890947237
    H: 0.03447278639216808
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
  law: sta
  source: truth
  decoupling: cancel
  model_fidelity: seed
  parameter_set: seed
