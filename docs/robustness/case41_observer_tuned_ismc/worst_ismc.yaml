name: case41_step_disturbance-mc527-ismc
description: 'Monte Carlo run 527 (the worst for ismc) of `trms montecarlo case41_step_disturbance
  --law ismc --runs 1000 --seed 1 --source observer --workers 2 --gains config/controllers/tuned/ismc_case41_p20_observer.yaml
  --out docs/robustness/case41_observer_tuned_ismc --quiet`: the drawn plant (perturbation),
  seed, noise and disturbances. trms sim and trms run reproduce it.'
duration: 15.0
rate_hz: 1000.0
seed: 2045460341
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
    I1: 0.15401461485303858
    I2: -0.04662644231142826
    b1: -0.1291833728150401
    a2: -0.06039516494960795
    b2: -0.19672123031248226
    Mg: -0.18236629232813084
    B1psi: -0.026455735234616556
    B2psi: 0.0013911796923387898
    B1phi: -0.025578829441017026
    B2phi: 0.008519437824909548
    Kgy: 0.13027410464798506
    K1: -0.14065945703944338
    K2: -0.18828319409625682
    T11: 0.12206337825343294
    T10: -0.10115563329058315
    T21: 0.17872259473259788
    T20: -0.07939090700363907
    Tp: 0.011036973779645576
    T0: 0.13098840767288228
    Kc: 0.047024458677005276
    H: -0.06334803073660389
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
  gains:
    ismc:
      pitch:
        a0: 6.70269
        a1: 17.9601
        a2: 3.27694
        eta: 0.383593
        zeta: 3.28741
        boundary: 0.938861
      yaw:
        a0: 33.5258
        a1: 37.3079
        a2: 4.84884
        eta: 6.9759
        zeta: 9.5323
        boundary: 0.660235
