name: plant_open_loop
description: >
  Pitch-only open-loop experiment (yaw locked, as labs lock the beam): voltage steps on the main
  rotor of the seed-fidelity plant with the seed parameters, and a matched impulse on the main
  rotor at t = 5 s (the seed's d(t - 5)). The beam swings towards the pitch where
  b1 tau1 + a1 tau1|tau1| = Mg sin(psi), tau1 = K1 u1 / T10, with the seed's light damping.
duration: 10.0
rate_hz: 1000
seed: 0
plant:
  parameter_set: seed
  fidelity: seed
  locked: yaw
  counts_per_turn: 4096
  noise_std: 0.0
  disturbances:
    - {channel: d3a, kind: impulse, amplitude: 1.0, t0: 5.0}
safety:
  watchdog_timeout: 0.1
open_loop:            # [t (s), u1 (V), u2 (V)], held until the next row
  - [0.0, 1.0, 0.0]
  - [7.0, 1.5, 0.0]
