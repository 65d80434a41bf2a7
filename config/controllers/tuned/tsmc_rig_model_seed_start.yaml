# The start of TSMC's tuning on rig_model_seed: the ISMC set tuned there (its surface
# e'' + a2 e' + a1 e + a0 z is TSMC's with c2 = a2, c1 = a1, c0 = a0), with the paper's
# terminal term beta = 1 (gamma 0.6, eps 0.01) added. trms tune from the default TSMC gains,
# with the bounds of c1 <= 16 and c0 <= 20 it had then, found no set within the control bounds
# there (best: yaw overshoot 34 %); docs/robustness.md.
/trms/controller:
  ros__parameters:
    tsmc:
      pitch:
        c1: 15.4788
        c2: 2.65434
        beta: 1.0
        gamma: 0.6
        eps: 0.01
        k: 0.106259
        zeta: 8.80008
        boundary: 0.541082
        c0: 33.3175
      yaw:
        c1: 39.4783
        c2: 1.205
        beta: 1.0
        gamma: 0.6
        eps: 0.01
        k: 7.23749
        zeta: 13.3153
        boundary: 0.481154
        c0: 37.4519
