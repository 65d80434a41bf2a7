name: case41_step_disturbance-mc28-smc
description: 'Monte Carlo run 28 (the worst for smc) of `trms montecarlo case41_step_disturbance
  --law smc --law ismc --law tsmc --law sta --runs 1000 --workers 2 --out docs/robustness/case41_truth
  --quiet`: the drawn plant (perturbation), seed, noise and disturbances. trms sim
  and trms run reproduce it.'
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
    I1: 0.08664313349290748
    I2: 0.16484210439360608
    b1: 0.1769442129234618
    a2: 0.12089846252722353
    b2: -0.15105298136179732
    Mg: -0.15022856070626026
    B1psi: 0.04649670011882048
    B2psi: -0.09151732689521364
    B1phi: -0.045939070309491015
    B2phi: -0.13046872935054904
    Kgy: 0.10486866522415506
    K1: 0.14179908145821885
    K2: -0.14687814917428474
    T11: 0.0067339747056138766
    T10: -0.04199482800096521
    T21: 0.11600612719232001
    T20: -0.01400307992980912
    Tp: 0.09232361965926911
    T0: 0.026441550631762734
    Kc: 0.19129924560781908
    H: -0.032146769620821164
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
