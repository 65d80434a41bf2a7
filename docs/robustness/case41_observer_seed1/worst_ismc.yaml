name: case41_step_disturbance-mc807-ismc
description: 'Monte Carlo run 807 (the worst for ismc) of `trms montecarlo case41_step_disturbance
  --law ismc --runs 1000 --seed 1 --source observer --workers 2 --out docs/robustness/case41_observer_seed1
  --quiet`: the drawn plant (perturbation), seed, noise and disturbances. trms sim
  and trms run reproduce it.'
duration: 15.0
rate_hz: 1000.0
seed: 874376665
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
    I1: 0.1531429928745553
    I2: 0.11531433858035489
    b1: -0.11564337443661694
    a2: 0.1130494301581843
    b2: -0.12471674033064356
    Mg: 0.034163238114447714
    B1psi: 0.1347942624290786
    B2psi: 0.09421104344764036
    B1phi: 0.08062478184159572
    B2phi: -0.04328757283183776
    Kgy: -0.0058521082803996705
    K1: -0.17850779264605743
    K2: -0.18849393224868988
    T11: 0.17269389336481222
    T10: -0.19523537206709124
    T21: -0.10820160159408206
    T20: 0.17976070324604426
    Tp: 0.03788796432120964
    T0: 0.17508114896685062
    Kc: 0.106753176457484
    H: -0.15170540938643262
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
