name: case41_step_disturbance-mc28-smc
description: 'Monte Carlo run 28 (the worst for smc) of `trms montecarlo case41_step_disturbance
  --law smc --law ismc --law tsmc --law sta --runs 300 --perturb 0.1 --workers 2 --out
  docs/robustness/case41_truth_p0.1 --quiet`: the drawn plant (perturbation), seed,
  noise and disturbances. trms sim and trms run reproduce it.'
duration: 15.0
rate_hz: 1000.0
seed: 539977091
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
    I1: 0.04332156674645374
    I2: 0.08242105219680304
    b1: 0.0884721064617309
    a2: 0.06044923126361176
    b2: -0.07552649068089866
    Mg: -0.07511428035313013
    B1psi: 0.02324835005941024
    B2psi: -0.04575866344760682
    B1phi: -0.022969535154745507
    B2phi: -0.06523436467527452
    Kgy: 0.05243433261207753
    K1: 0.07089954072910942
    K2: -0.07343907458714237
    T11: 0.0033669873528069383
    T10: -0.020997414000482606
    T21: 0.058003063596160004
    T20: -0.00700153996490456
    Tp: 0.046161809829634554
    T0: 0.013220775315881367
    Kc: 0.09564962280390954
    H: -0.016073384810410582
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
  law: smc
  source: truth
  decoupling: cancel
  model_fidelity: seed
  parameter_set: seed
