"""The plant node's and the bridge node's parameters, one declaration each (no ROS import).

The plant node declares :data:`PLANT_PARAMETERS`, the bridge node :data:`SOURCE_PARAMETERS`
and its own; the scenario's ``plant:`` and ``safety:`` sections accept exactly the keys
declared for them here (:func:`trms_common.parameters.scenario_keys`), and the scenario's
translation to node parameters, :class:`~trms_plant.params.PlantConfig`'s checks and
``config/plant.yaml`` (``trms params plant``) all follow from these tuples. Adding a plant
parameter is one :class:`~trms_common.parameters.Param` here, and its use in the core.
"""
from __future__ import annotations

from trms_common.parameters import RT_PROCESS_PRIORITY, START_DELAY_S, Param

from .params import FIDELITIES

RUN = ('run',)
PLANT = ('plant',)
SAFETY = ('safety',)

# The safety supervisor's limits: live in both sources. ``u_max`` is also the plant core's
# clamp, so a scenario may give it in ``plant:`` or (winning) in ``safety:``.
SAFETY_PARAMETERS = (
    Param('u_max', 2.5, 'input clamp', 'V', low=0.0, high=24.0, above=True, live=True,
          scenario=('plant', 'safety')),
    Param('watchdog_timeout', 0.1, 'no valid command for this long -> 0 V and a fault', 's',
          low=0.0, high=10.0, above=True, live=True, scenario=SAFETY),
    Param('latch_watchdog', True, 'a watchdog fault stays until /trms/reset_faults', live=True,
          scenario=SAFETY),
    Param('pitch_envelope', [-1.1, 1.1], 'pitch outside [low, high] -> 0 V and a latched fault',
          'rad', length=(2,), live=True, scenario=SAFETY),
    Param('yaw_envelope', [-2.9, 2.9], 'yaw outside [low, high] -> 0 V and a latched fault',
          'rad', length=(2,), live=True, scenario=SAFETY),
)

# What both sources of samples declare: the run's rate and length, the safety limits, the
# start gate and its checks, and the sampling thread's priority.
RUN_PARAMETERS = (
    Param('rate_hz', 1000.0, 'loop rate', 'Hz', low=1.0, high=20000.0, scenario=RUN),
    Param('duration', 0.0, 'stop after this much sample time; 0 runs until stopped', 's',
          low=0.0, scenario=RUN),
)
GATE_PARAMETERS = (
    Param('start_peers', 1, 'measurement subscribers to wait for before sample 0', low=0),
    Param('start_command_peers', 1, 'command publishers to wait for (the controller)', low=0),
    Param('start_applied_peers', 0, 'applied_command subscribers to wait for (an estimator)',
          low=0),
    # The gate sees a reader matched from the writer's side; the reader may take longer to
    # match the writer (Fast DDS discovery is asymmetric), and drops what comes before. On a
    # loaded two-core machine that took over 2 s once (an observer missed 2412 samples).
    Param('start_delay', START_DELAY_S, 'wall time between the peers appearing and sample 0', 's',
          low=0.0),
    Param('start_timeout', 30.0, 'wall time to wait for the peers (0: forever), then exit 3',
          's', low=0.0),
    Param('command_writers', 1, 'publishers of /trms/command the run expects; more: 0 V and a '
          'latched fault naming them (0: no check)', low=0),
)
RT_PRIORITY = Param('rt_priority', 0, 'SCHED_FIFO priority of the sampling thread, if the '
                    'system permits it (0: normal scheduling)', low=0, high=99)
SOURCE_PARAMETERS = RUN_PARAMETERS + SAFETY_PARAMETERS + GATE_PARAMETERS + (RT_PRIORITY,)

PLANT_PARAMETERS = (
    Param('mode', 'lockstep', 'lockstep (the plant owns /clock) or realtime (absolute wall '
          'deadlines)', choices=('lockstep', 'realtime')),
) + RUN_PARAMETERS + (
    Param('seed', 0, 'seed of the random generator (noise, gusts, random perturbation)', low=0,
          scenario=RUN),
    Param('parameter_set', 'seed', 'physical parameters: seed, feedback_33_949, or a path to a '
          'parameter YAML', scenario=PLANT),
    Param('fidelity', 'seed', 'seed (static cross reaction) or full (cross-reaction lag, '
          'Coulomb friction)', choices=FIDELITIES, scenario=PLANT),
    Param('perturbation', '', 'relative parameter changes, a mapping, e.g. "{I1: 0.1, Kc: -0.2}"',
          yaml=True, scenario=PLANT),
    Param('perturbation_random', 0.0, 'bound of a uniform relative perturbation drawn per '
          'parameter at each reset', low=0.0, high=0.9, scenario=PLANT),
    Param('pitch_stops', [-1.2, 1.2], 'mechanical pitch stops [low, high]', 'rad', length=(2,),
          scenario=PLANT),
    Param('yaw_stops', [-3.0, 3.0], 'mechanical yaw stops [low, high]', 'rad', length=(2,),
          scenario=PLANT),
    Param('counts_per_turn', 4096, 'encoder counts per turn; 0 disables quantization', low=0,
          scenario=PLANT),
    Param('noise_std', 0.0, 'encoder noise standard deviation', 'rad', low=0.0,
          scenario=PLANT),
    Param('disturbances', '', 'disturbance schedules, a list, e.g. "[{channel: d3a, kind: '
          'impulse, amplitude: 1.0, t0: 5.0}]" (docs/plant.md)', yaml=True, scenario=PLANT),
    Param('locked', 'none', 'axis held at its initial angle', choices=('none', 'pitch', 'yaw'),
          scenario=PLANT),
    Param('coulomb_velocity', 1e-3, 'velocity scale of the Coulomb friction\'s tanh', 'rad/s',
          low=0.0, above=True, scenario=PLANT),
    Param('substeps', 1, 'RK4 sub-steps per period', low=1, high=100, scenario=PLANT),
    Param('initial_state', [0.0] * 7, 'x0 = psi, psi_rate, phi, phi_rate, tau1, tau2[, M_R]',
          length=(6, 7), scenario=PLANT),
    # A physical rig's imperfections, which the model lacks (docs/plant.md): the plant core
    # applies them around the model, and identification estimates them.
    Param('dead_zone', [0.0, 0.0], 'actuator dead zone of the main and tail rotor: a motor '
          'voltage within +-dead_zone drives nothing, outside it the excess does', 'V',
          length=(2,), low=0.0, scenario=PLANT),
    Param('voltage_offset', [0.0, 0.0], 'voltage offset of the main and tail rotor\'s '
          'amplifier, added to the applied voltage before the dead zone', 'V', length=(2,),
          scenario=PLANT),
    Param('encoder_offset', [0.0, 0.0], 'zero offset of the pitch and yaw encoder: the '
          'measured angle is the true one plus this', 'rad', length=(2,), scenario=PLANT),
    Param('input_delay', 0, 'transport delay of both voltages, whole periods', low=0, high=100,
          scenario=PLANT),
) + SAFETY_PARAMETERS + GATE_PARAMETERS + (
    Param('lockstep_timeout', 1.0, 'lockstep: wall time to wait for a command before counting '
          'a miss', 's', low=0.0, above=True, live=True),
    Param('start_clock_peers', 0, 'lockstep: /clock subscribers to wait for (the reference '
          'node\'s trigger, the recorder, and the clock of each node on sim time)', low=0),
    Param('start_state_peers', 0, 'state/truth subscribers to wait for (a controller on '
          'truth)', low=0),
    RT_PRIORITY,
    RT_PROCESS_PRIORITY,
)

PLANT_YAML_HEADER = (
    'Plant simulator node parameters (ros2 run trms_plant plant_node --ros-args --params-file',
    'config/plant.yaml). Every key is optional; the values below are the defaults. Written by',
    '`trms params plant` from trms_plant/node_parameters.py: edit that, not this file.',
)
