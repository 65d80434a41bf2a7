name: case41_step_disturbance
description: >
  The paper's case 4.1: step tracking with a disturbance on both control channels at t = 5 s.
  A 0.2 rad pitch step and a 0.5 rad yaw step at t = 0 through the reference prefilter
  (w = 3 rad/s: y_d is within 2 % after 3 s, so the step has settled before the disturbance). The paper's d(t - 5) (1 at t = 5, 0 elsewhere) is taken as an impulse on the
  matched channels d3a and d3b of area 0.2: the rotor states jump by 0.2 at t = 5 s (about a
  fifth of their hover value). ISMC from the true state, seed parameters and fidelity.
duration: 15.0
rate_hz: 1000
seed: 0
plant:
  parameter_set: seed
  fidelity: seed
  counts_per_turn: 4096
  disturbances:
    - {channel: d3a, kind: impulse, amplitude: 0.2, t0: 5.0}
    - {channel: d3b, kind: impulse, amplitude: 0.2, t0: 5.0}
reference:
  pitch: [{kind: step, t0: 0.0, amplitude: 0.2, prefilter: 3.0}]
  yaw: [{kind: step, t0: 0.0, amplitude: 0.5, prefilter: 3.0}]
controller:
  law: ismc
  source: truth
  decoupling: cancel
  model_fidelity: seed
  parameter_set: seed
