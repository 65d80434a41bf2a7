name: case41_step_disturbance-mc530-ismc
description: 'Monte Carlo run 530 (the worst for ismc) of `trms montecarlo case41_step_disturbance
  --law smc --law ismc --law tsmc --law sta --runs 1000 --workers 2 --out docs/robustness/case41_truth
  --quiet`: the drawn plant (perturbation), seed, noise and disturbances. trms sim
  and trms run reproduce it.'
duration: 15.0
rate_hz: 1000.0
seed: 2030335127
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
    I1: -0.15632759594710102
    I2: -0.09023823119394919
    b1: 0.18137786375655895
    a2: -0.19862683521052046
    b2: -0.16735377054936312
    Mg: -0.18603535972778934
    B1psi: 0.04081859624210432
    B2psi: -0.04432139495783574
    B1phi: -0.027067744987633008
    B2phi: 0.09071280228319079
    Kgy: -0.12799400683262513
    K1: 0.004410608973678454
    K2: -0.05855383757486324
    T11: 0.1425028698352418
    T10: -0.12069728242972509
    T21: 0.14959685249238314
    T20: 0.18880393664621525
    Tp: 0.0934872856683499
    T0: -0.054862474867607786
    Kc: 0.15523844370161816
    H: -0.1554710218080389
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
