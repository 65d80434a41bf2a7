# What `trms identify` writes into rig.yaml for closing the loop on the identified model,
# besides the model itself (parameter set, fidelity, the actuator's dead zones and offsets).
#
# estimator: the observer's error poles for a rig. The estimator's own default (10 rad/s,
# config/estimation.yaml) passes a 4096-count encoder's quantization into the rotor-state
# estimates; through the yaw law's cancellation of the coupling the tail rotor's voltage then
# varies by 20-27 V/s on case 4.3 (ten rigs of the identification bench, docs/identification.md).
# 6 rad/s halves that (9-10 V/s at worst) and leaves the settling of both axes as it was.
estimator:
  source: observer
  observer:
    pitch: {lambda: 6.0}
    yaw: {lambda: 6.0}
