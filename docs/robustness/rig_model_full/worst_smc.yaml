name: rig_model_full-mc715-smc
description: 'Monte Carlo run 715 (the worst for smc) of `trms montecarlo rig_model_full
  --law ismc --law tsmc --law smc --runs 1000 --seed 1 --workers 2 --bounds settling_time,overshoot_pct,steady_state_error_pct,u_max
  --out docs/robustness/rig_model_full --quiet`: the drawn plant (perturbation), seed,
  noise and disturbances. trms sim and trms run reproduce it.'
duration: 15.0
rate_hz: 1000.0
seed: 319236539
plant:
  parameter_set: feedback_33_949
  fidelity: full
  counts_per_turn: 4096
  noise_std: 0.0005
  disturbances:
  - channel: d3a
    kind: impulse
    amplitude: 0.2
    t0: 9.0
  - channel: d3b
    kind: impulse
    amplitude: 0.2
    t0: 9.0
  perturbation:
    I1: -0.18107677653870882
    I2: 0.0288497328878905
    a1: -0.11381726366046614
    b1: -0.032066861160429394
    a2: -0.011553169973119226
    b2: -0.13567225096224633
    Mg: 0.1653096382709598
    B1psi: 0.0686839630884627
    B2psi: 0.09089229266692878
    B1phi: 0.055778631504840914
    B2phi: 0.174862519909672
    Kgy: 0.09082656223056396
    K1: -0.06260477469053721
    K2: -0.19515587242401433
    T11: 0.1749124855474004
    T10: -0.09450918175908517
    T21: -0.19551206117376208
    T20: 0.11822276327419795
    Tp: -0.10852653224574174
    T0: 0.19885986956800017
    Kc: 0.19916686261466732
    H: 0.04638452966477388
reference:
  pitch:
  - kind: step
    t0: 1.0
    amplitude: 0.2
    prefilter: 1.7
  yaw:
  - kind: step
    t0: 1.0
    amplitude: 0.5
    prefilter: 1.7
controller:
  law: smc
  source: truth
  decoupling: cancel
  model_fidelity: full
  parameter_set: feedback_33_949
  gains:
    ismc:
      pitch:
        a0: 20.4967
        a1: 22.022
        a2: 5.54939
        eta: 2.16328
        zeta: 5.17041
        boundary: 0.170174
      yaw:
        a0: 37.7016
        a1: 38.7667
        a2: 3.12109
        eta: 3.53875
        zeta: 16.8012
        boundary: 0.280937
    tsmc:
      pitch:
        c1: 37.6054
        c2: 2.74994
        beta: 0.921805
        gamma: 0.6
        eps: 0.01
        k: 1.99962
        zeta: 2.65997
        boundary: 0.398649
        c0: 22.5048
      yaw:
        c1: 26.7111
        c2: 2.86544
        beta: 2.66529
        gamma: 0.6
        eps: 0.01
        k: 0.471261
        zeta: 17.1328
        boundary: 0.0374053
        c0: 37.0735
    smc:
      pitch:
        c1: 15.8364
        c2: 1.40025
        k: 0.708382
        c0: 9.10012
      yaw:
        c1: 12.015
        c2: 4.83475
        k: 3.83782
        c0: 5.99488
estimator:
  model_fidelity: full
  parameter_set: feedback_33_949
