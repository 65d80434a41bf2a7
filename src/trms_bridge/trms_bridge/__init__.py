"""The hardware bridge to a physical TRMS: the serial protocol (:mod:`.protocol`), the
bridge's core (calibration, clock sync, the safety supervisor of :mod:`trms_interface`) and its
node, a source of samples like the simulator's; the device emulator (:mod:`.emulator`, which
simulates a rig with the model) and the reference firmware, for running the rig path without
a rig."""
