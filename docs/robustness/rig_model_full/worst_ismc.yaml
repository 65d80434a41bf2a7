name: rig_model_full-mc715-ismc
description: 'Monte Carlo run 715 (the worst for ismc) of `trms montecarlo rig_model_full
  --law ismc --law tsmc --law smc --runs 1000 --seed 1 --workers 2 --bounds settling_time,overshoot_pct,steady_state_error_pct,u_max
  --out docs/robustness/rig_model_full_issue_bounds --quiet`: the drawn plant (perturbation),
  seed, noise and disturbances. trms sim and trms run reproduce it.'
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
    prefilter: 2.0
  yaw:
  - kind: step
    t0: 1.0
    amplitude: 0.5
    prefilter: 2.0
controller:
  law: ismc
  source: truth
  decoupling: cancel
  model_fidelity: full
  parameter_set: feedback_33_949
  gains:
    ismc:
      pitch:
        a0: 9.17398
        a1: 26.163
        a2: 3.00319
        eta: 2.89066
        zeta: 4.50659
        boundary: 0.390232
      yaw:
        a0: 32.7498
        a1: 38.4743
        a2: 2.34961
        eta: 0.685191
        zeta: 12.3177
        boundary: 0.325624
    tsmc:
      pitch:
        c1: 19.3221
        c2: 1.91703
        beta: 1.16444
        gamma: 0.6
        eps: 0.01
        k: 2.62861
        zeta: 1.01278
        boundary: 0.0756787
        c0: 8.47273
      yaw:
        c1: 39.5571
        c2: 1.02084
        beta: 3.41708
        gamma: 0.6
        eps: 0.01
        k: 4.10413
        zeta: 17.9694
        boundary: 0.0787052
        c0: 34.355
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
