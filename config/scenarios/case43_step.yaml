name: case43_step
description: >
  Step tracking (the paper's case 4.3 in shape): a 0.2 rad pitch step and a 0.5 rad yaw step at
  t = 1 s, each through the reference prefilter (w/(s + w))^4, w = 2 rad/s (2 % settling of y_d in 4.5 s), so that y_d has
  continuous derivatives up to the third. Seed parameters, seed fidelity, control from the true
  state with the coupling cancelled.
duration: 10.0
rate_hz: 1000
seed: 0
plant:
  parameter_set: seed
  fidelity: seed
  counts_per_turn: 4096
reference:
  pitch: [{kind: step, t0: 1.0, amplitude: 0.2, prefilter: 2.0}]
  yaw: [{kind: step, t0: 1.0, amplitude: 0.5, prefilter: 2.0}]
controller:
  law: ismc
  source: truth
  decoupling: cancel
  model_fidelity: seed
  parameter_set: seed
