name: case42_sine
description: >
  The paper's case 4.2 in shape: sine tracking on both axes. The paper asks for
  y_d = sin(2 pi t) rad (1 rad at 1 Hz), which needs far more than the rig's +-2.5 V (the pitch
  rotor alone lags by T11/T10 = 2 s). Scaled to what the rig follows with little saturation:
  0.2 rad on pitch and 0.4 rad on yaw at 0.1 Hz, both starting at t = 0 like the paper's.
duration: 50.0
rate_hz: 1000
seed: 0
plant:
  parameter_set: seed
  fidelity: seed
  counts_per_turn: 4096
reference:
  pitch: [{kind: sine, amplitude: 0.2, frequency: 0.1}]
  yaw: [{kind: sine, amplitude: 0.4, frequency: 0.1}]
controller:
  law: ismc
  source: truth
  decoupling: cancel
  model_fidelity: seed
  parameter_set: seed
