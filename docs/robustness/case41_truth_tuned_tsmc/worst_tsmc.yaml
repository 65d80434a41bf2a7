name: case41_step_disturbance-mc57-tsmc
description: 'Monte Carlo run 57 (the worst for tsmc) of `trms montecarlo case41_step_disturbance
  --law tsmc --runs 300 --seed 1 --workers 2 --gains config/controllers/tuned/tsmc_case41_p20.yaml
  --out docs/robustness/case41_truth_tuned_tsmc --quiet`: the drawn plant (perturbation),
  seed, noise and disturbances. trms sim and trms run reproduce it.'
duration: 15.0
rate_hz: 1000.0
seed: 1146282516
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
    I1: 0.038882439956523074
    I2: -0.054174050753882014
    b1: 0.15198044923681991
    a2: -0.13640831348307514
    b2: -0.19263582752692218
    Mg: -0.16011999853415088
    B1psi: 0.009596814810005322
    B2psi: 0.0369074798479104
    B1phi: 0.13356112734976777
    B2phi: 0.1818591927594746
    Kgy: -0.039478230050034396
    K1: 0.1294780697832119
    K2: -0.0379321012602635
    T11: -0.05173719042124045
    T10: -0.14692228477631608
    T21: 0.14746135340527666
    T20: -0.06555709447389724
    Tp: 0.05867644044520676
    T0: 0.006866191560470192
    Kc: 0.19873500997263271
    H: -0.09774640711025029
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
  law: tsmc
  source: truth
  decoupling: cancel
  model_fidelity: seed
  parameter_set: seed
  gains:
    tsmc:
      pitch:
        c1: 39.6021
        c2: 1.12452
        beta: 3.98267
        gamma: 0.6
        eps: 0.01
        k: 0.400035
        zeta: 0.26177
        boundary: 0.063015
        c0: 0.0
      yaw:
        c1: 38.8064
        c2: 2.66008
        beta: 2.66798
        gamma: 0.6
        eps: 0.01
        k: 4.19945
        zeta: 10.6634
        boundary: 0.150269
        c0: 0.0
