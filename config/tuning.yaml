# Search bounds of `trms tune`: per law and axis, each gain searched as [low, high] (log: true
# searches its logarithm, for gains whose sensible values span decades). A gain not listed keeps
# the value of the law's gain file (config/controllers/<law>.yaml). Every gain set inside these
# bounds is a valid one (positive surface coefficients; for ismc, a2 a1 > a0 is checked per
# candidate and an unstable surface is discarded). Units as in the gain files.
smc:
  pitch: {c1: [0.5, 16.0, log], c2: [0.5, 12.0, log], k: [0.05, 5.0, log]}
  yaw: {c1: [0.5, 16.0, log], c2: [0.5, 12.0, log], k: [1.0, 40.0, log]}
ismc:
  pitch: {a0: [0.5, 40.0, log], a1: [2.0, 40.0, log], a2: [1.0, 12.0, log],
          eta: [0.05, 4.0, log], zeta: [0.2, 10.0, log], boundary: [0.02, 1.0, log]}
  yaw: {a0: [0.5, 40.0, log], a1: [2.0, 40.0, log], a2: [1.0, 12.0, log],
        eta: [0.1, 10.0, log], zeta: [0.5, 20.0, log], boundary: [0.02, 1.0, log]}
tsmc:
  pitch: {c1: [0.5, 40.0, log], c2: [0.5, 12.0, log], beta: [0.0, 4.0], k: [0.05, 4.0, log],
          zeta: [0.2, 10.0, log], boundary: [0.02, 1.0, log]}
  yaw: {c1: [0.5, 40.0, log], c2: [0.5, 12.0, log], beta: [0.0, 4.0], k: [0.1, 10.0, log],
        zeta: [0.5, 20.0, log], boundary: [0.02, 1.0, log]}
sta:
  pitch: {c1: [0.5, 16.0, log], c2: [0.5, 12.0, log], alpha: [0.1, 10.0, log],
          beta: [0.05, 10.0, log]}
  yaw: {c1: [0.5, 16.0, log], c2: [0.5, 12.0, log], alpha: [0.2, 20.0, log],
        beta: [0.1, 20.0, log]}
# The integral term c0 of SMC, TSMC and STA (trms tune --integral): searched with these bounds;
# without --integral c0 keeps the gain file's value (0: the paper's form).
integral:
  pitch: {c0: [0.1, 40.0, log]}
  yaw: {c0: [0.1, 40.0, log]}
