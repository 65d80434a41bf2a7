name: case41_step_disturbance-mc266-ismc
description: 'Monte Carlo run 266 (the worst for ismc) of `trms montecarlo case41_step_disturbance
  --law smc --law ismc --law tsmc --law sta --runs 300 --perturb 0.1 --workers 2 --out
  docs/robustness/case41_truth_p0.1 --quiet`: the drawn plant (perturbation), seed,
  noise and disturbances. trms sim and trms run reproduce it.'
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
    I1: -0.018925578837370824
    I2: 0.08929719799260816
    b1: 0.09822877383663928
    a2: 0.07867405362309676
    b2: -0.08378701411346459
    Mg: -0.08473821647554787
    B1psi: 0.06818810093373884
    B2psi: 0.058640924936965266
    B1phi: -0.08860442182532752
    B2phi: -0.08605728822104197
    Kgy: 0.061432098745918484
    K1: -0.03713409571646045
    K2: -0.027693611483680464
    T11: -0.02183833682260808
    T10: -0.09598877311495405
    T21: 0.009282944104487004
    T20: -0.07673659456797582
    Tp: 0.029123391812038713
    T0: -0.08071379496191665
    Kc: 0.09137071781894474
    H: 0.06894557278433616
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
