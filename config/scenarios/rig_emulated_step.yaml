name: rig_emulated_step
description: >
  The rig path end to end, without a rig: the device emulator (the seed plant behind a
  pseudo-terminal, speaking docs/bridge-protocol.md) stands in for the TRMS and its
  microcontroller, and the bridge node drives it in realtime at 1 kHz. A 0.2 rad pitch step at
  t = 1 s (prefilter w = 3 rad/s), yaw held at 0, ISMC from the nonlinear observer (a rig has no
  true state). The emulated pitch encoder reads 517 counts at rest, as if powered up off zero:
  the bridge zeroes both axes at rest before sample 0. For a real rig, copy this file, set
  bridge.port to the device (e.g. /dev/ttyACM0), drop bridge.emulator, and see docs/hardware.md.
duration: 8.0
rate_hz: 1000
seed: 0
plant:
  parameter_set: seed
  fidelity: seed
  counts_per_turn: 4096
  noise_std: 0.0
safety:
  watchdog_timeout: 0.1
reference:
  pitch: [{kind: step, t0: 1.0, amplitude: 0.2, prefilter: 3.0}]
  yaw: [{kind: hold, value: 0.0}]
controller:
  law: ismc
  source: observer
  decoupling: cancel
  model_fidelity: seed
  parameter_set: seed
  # A rig loop has more delay than the simulated one (serial link, one more hop through the
  # estimator): slower surface poles (triple pole at -1.5) and a wider boundary layer keep the
  # quantized encoder's noise, amplified by the observer, from turning into chattering.
  gains:
    ismc:
      pitch: {a0: 3.375, a1: 6.75, a2: 4.5, boundary: 0.5}
      yaw: {boundary: 0.5}
bridge:
  port: emulator
  calibration:
    pitch: {counts_per_turn: 4096, sign: 1, offset: 0}
    yaw: {counts_per_turn: 4096, sign: 1, offset: 0}
  zero_at_start: true
  zero_samples: 300
  emulator: {pitch_offset: 517, watchdog_ms: 50}
