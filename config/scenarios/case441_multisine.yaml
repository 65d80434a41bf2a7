name: case441_multisine
description: >
  The paper's section 4.4.1 references, y1d = 0.7 sin(0.1 t) + 0.5 sin(4 t) + 0.2 sin(3 t) and
  y2d = sin(t) + 0.3 sin(0.4 t) + 0.55 sin(0.4 t) (omega in rad/s), with the wind gust on pitch at
  t = 8 s. Amplitudes scaled by 0.04 (pitch: its 4 rad/s term alone needs about 1.7 V at 0.02 rad)
  and 0.2 (yaw) to stay within +-2.5 V and the
  envelope: the shape is the paper's, the size is what the rig can follow.
duration: 30.0
rate_hz: 1000
seed: 0
plant:
  parameter_set: seed
  fidelity: seed
  counts_per_turn: 4096
  disturbances:
    - {channel: d2a, kind: gust, amplitude: 0.3, frequency: 1.0, t0: 8.0, t1: 13.0}
reference:
  pitch: [{kind: multisine, components: [[0.028, 0.1], [0.02, 4.0], [0.008, 3.0]]}]
  yaw: [{kind: multisine, components: [[0.2, 1.0], [0.06, 0.4], [0.11, 0.4]]}]
controller:
  law: ismc
  source: truth
  decoupling: cancel
  model_fidelity: seed
  parameter_set: seed
