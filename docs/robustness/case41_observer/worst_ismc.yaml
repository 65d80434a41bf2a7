name: case41_step_disturbance-mc44-ismc
description: 'Monte Carlo run 44 (the worst for ismc) of `trms montecarlo case41_step_disturbance
  --law smc --law ismc --law tsmc --law sta --runs 300 --source observer --workers
  2 --out docs/robustness/case41_observer --quiet`: the drawn plant (perturbation),
  seed, noise and disturbances. trms sim and trms run reproduce it.'
duration: 15.0
rate_hz: 1000.0
seed: 1516849931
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
    I1: 0.10196013534599796
    I2: 0.0755759165144696
    b1: 0.07430893363008939
    a2: 0.10863775536095516
    b2: -0.04055754851315774
    Mg: -0.15236566350409514
    B1psi: 0.12717337765930198
    B2psi: -0.06179100577557062
    B1phi: 0.07670504642258319
    B2phi: 0.19538636374982693
    Kgy: 0.08070469417791404
    K1: 0.1626742924525023
    K2: -0.1946580205462048
    T11: 0.04148698794136804
    T10: -0.16107092312472637
    T21: 0.1490018523297762
    T20: 0.1840991012125141
    Tp: -0.18633856898572684
    T0: -0.1466954598524368
    Kc: 0.13310441405975826
    H: 0.07475457079584669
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
  source: observer
  decoupling: cancel
  model_fidelity: seed
  parameter_set: seed
