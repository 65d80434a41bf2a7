# Estimator node parameters and gains (ros2 run trms_estimation estimator_node --ros-args
# --params-file config/estimation.yaml). docs/estimation.md gives the tuning rules.
/trms/estimator:
  ros__parameters:
    source: observer          # observer, ured (+ rotor model), or truth (simulation only)
    parameter_set: seed       # model of the observer and of the rotor model
    model_fidelity: seed      # seed or full (cross-reaction lag)
    ured:                     # k2 > 2 L (|f''| <= L), k1 ~ 1.5 sqrt(k2); mu: uniform convergence;
                              # rotor_gain: rate-innovation correction of the rotor model (0: open loop)
      pitch: {k1: 2.37, k2: 2.5, mu: 2.0, rotor_gain: 0.0}
      yaw: {k1: 2.37, k2: 2.5, mu: 2.0, rotor_gain: 0.0005}
    observer:                 # error poles of each subsystem (rad/s)
      pitch: {lambda: 10.0}
      yaw: {lambda: 10.0}
