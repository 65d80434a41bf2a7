# Plant simulator node parameters (ros2 run trms_plant plant_node --ros-args --params-file ...).
# Every key is optional; the values below are the defaults. docs/plant.md explains each one.
/trms/plant:
  ros__parameters:
    mode: lockstep              # lockstep (plant owns /clock) or realtime (wall-clock deadlines)
    rate_hz: 1000.0
    duration: 0.0               # s of plant time, then exit 0; 0 runs until stopped
    seed: 0
    parameter_set: seed         # seed, feedback_33_949, or a path to a parameter YAML
    fidelity: seed              # seed or full
    perturbation: ""            # YAML mapping of relative changes, e.g. "{I1: 0.1, Kc: -0.2}"
    perturbation_random: 0.0
    u_max: 2.5                  # V
    pitch_stops: [-1.2, 1.2]    # rad, mechanical
    yaw_stops: [-3.0, 3.0]
    counts_per_turn: 4096       # encoder; 0 disables quantization
    noise_std: 0.0              # rad
    disturbances: ""            # YAML list, e.g. "[{channel: d3a, kind: impulse, amplitude: 1.0, t0: 5.0}]"
    locked: none                # none, pitch or yaw
    coulomb_velocity: 0.001     # rad/s
    substeps: 1
    initial_state: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    watchdog_timeout: 0.1       # s
    latch_watchdog: true
    pitch_envelope: [-1.1, 1.1] # rad: outside -> 0 V, latched fault
    yaw_envelope: [-2.9, 2.9]
    lockstep_timeout: 1.0       # wall s to wait for a command before counting a miss
    start_peers: 1              # measurement subscribers to wait for before sample 0
    start_command_peers: 1      # command publishers to wait for (the controller)
    start_applied_peers: 0      # applied_command subscribers to wait for (an estimator)
    start_clock_peers: 0        # lockstep: /clock subscribers to wait for (the reference node)
    start_state_peers: 0        # state/truth subscribers to wait for (a controller on truth)
    start_delay: 2.0            # wall s between the peers appearing and sample 0 (discovery)
    start_timeout: 30.0
    rt_priority: 0              # realtime: SCHED_FIFO priority of the stepping thread (0: off)
    rt_process_priority: 0      # SCHED_FIFO priority of every thread of the node (0: off)
