# Plant simulator node parameters (ros2 run trms_plant plant_node --ros-args --params-file
# config/plant.yaml). Every key is optional; the values below are the defaults. Written by
# `trms params plant` from trms_plant/node_parameters.py: edit that, not this file.
/trms/plant:
  ros__parameters:
    # lockstep (the plant owns /clock) or realtime (absolute wall deadlines); one of lockstep, realtime
    mode: lockstep
    # loop rate [Hz]; in [1, 20000]
    rate_hz: 1000.0
    # stop after this much sample time; 0 runs until stopped [s]; >= 0
    duration: 0.0
    # seed of the random generator (noise, gusts, random perturbation); >= 0
    seed: 0
    # physical parameters: seed, feedback_33_949, or a path to a parameter YAML
    parameter_set: seed
    # seed (static cross reaction) or full (cross-reaction lag, Coulomb friction); one of seed, full
    fidelity: seed
    # relative parameter changes, a mapping, e.g. "{I1: 0.1, Kc: -0.2}"; YAML text
    perturbation: ""
    # bound of a uniform relative perturbation drawn per parameter at each reset; in [0, 0.9]
    perturbation_random: 0.0
    # mechanical pitch stops [low, high] [rad]; 2 numbers
    pitch_stops: [-1.2, 1.2]
    # mechanical yaw stops [low, high] [rad]; 2 numbers
    yaw_stops: [-3.0, 3.0]
    # encoder counts per turn; 0 disables quantization; >= 0
    counts_per_turn: 4096
    # encoder noise standard deviation [rad]; >= 0
    noise_std: 0.0
    # disturbance schedules, a list, e.g. "[{channel: d3a, kind: impulse, amplitude: 1.0, t0: 5.0}]" (docs/plant.md); YAML text
    disturbances: ""
    # axis held at its initial angle; one of none, pitch, yaw
    locked: none
    # velocity scale of the Coulomb friction's tanh [rad/s]; > 0
    coulomb_velocity: 0.001
    # RK4 sub-steps per period; in [1, 100]
    substeps: 1
    # x0 = psi, psi_rate, phi, phi_rate, tau1, tau2[, M_R]; 6 or 7 numbers
    initial_state: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    # actuator dead zone of the main and tail rotor: a motor voltage within +-dead_zone drives nothing, outside it the excess does [V]; 2 numbers, >= 0
    dead_zone: [0.0, 0.0]
    # voltage offset of the main and tail rotor's amplifier, added to the applied voltage before the dead zone [V]; 2 numbers
    voltage_offset: [0.0, 0.0]
    # zero offset of the pitch and yaw encoder: the measured angle is the true one plus this [rad]; 2 numbers
    encoder_offset: [0.0, 0.0]
    # transport delay of both voltages, whole periods; in [0, 100]
    input_delay: 0
    # encoder faults, a list, e.g. "[{kind: encoder_glitch, t0: 2.0, axis: pitch, counts: 300}]": the scenario's faults block (trms_interface.faults); YAML text
    faults: ""
    # input clamp [V]; > 0, <= 24; live
    u_max: 2.5
    # no valid command for this long -> 0 V and a fault [s]; > 0, <= 10; live
    watchdog_timeout: 0.1
    # a watchdog fault stays until /trms/reset_faults; live
    latch_watchdog: true
    # pitch outside [low, high] -> 0 V and a latched fault [rad]; 2 numbers; live
    pitch_envelope: [-1.1, 1.1]
    # yaw outside [low, high] -> 0 V and a latched fault [rad]; 2 numbers; live
    yaw_envelope: [-2.9, 2.9]
    # an angle moving faster than this between two samples (an encoder glitch) -> 0 V and a latched fault (0: no check) [rad/s]; >= 0; live
    max_rate: 20.0
    # an angle reading the same for this long while its rotor is at u_max (a stuck encoder) -> 0 V and a latched fault (0: no check) [s]; >= 0; live
    stuck_timeout: 1.0
    # the nodes sample 0 waits for, by name (relative to the namespace, or absolute; separated by commas or spaces): each announced, every link among them matched. The start_*_peers counts add to it
    start_nodes: ""
    # measurement subscribers to wait for before sample 0; >= 0
    start_peers: 1
    # command publishers to wait for (the controller); >= 0
    start_command_peers: 1
    # applied_command subscribers to wait for (an estimator); >= 0
    start_applied_peers: 0
    # wall time between the peers appearing and sample 0 [s]; >= 0
    start_delay: 2.0
    # wall time to wait for the peers (0: forever), then exit 3 [s]; >= 0
    start_timeout: 30.0
    # publishers of /trms/command the run expects; more: 0 V and a latched fault naming them (0: no check); >= 0
    command_writers: 1
    # lockstep: wall time to wait for a command before counting a miss [s]; > 0; live
    lockstep_timeout: 1.0
    # lockstep: /clock subscribers to wait for (the reference node's trigger, the recorder, and the clock of each node on sim time); >= 0
    start_clock_peers: 0
    # state/truth subscribers to wait for (a controller on truth); >= 0
    start_state_peers: 0
    # SCHED_FIFO priority of the sampling thread, if the system permits it (0: normal scheduling); in [0, 99]
    rt_priority: 0
    # SCHED_FIFO priority of every thread of the node, if the system permits it (0: normal scheduling); in [0, 99]
    rt_process_priority: 0
