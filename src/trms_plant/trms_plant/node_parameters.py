"""The plant node's parameters, one declaration each (no ROS import).

The plant node declares :data:`PLANT_PARAMETERS`, with those both sources of samples declare
(:mod:`trms_common.source_parameters`, which the bridge declares too); the scenario's
``plant:`` and ``safety:`` sections accept exactly the keys declared for them here
(:func:`trms_common.parameters.scenario_keys`), and the scenario's translation to node
parameters, :class:`~trms_plant.params.PlantConfig`'s checks and
``config/plant.yaml`` (``trms params plant``) all follow from these tuples. Adding a plant
parameter is one :class:`~trms_common.parameters.Param` here, and its use in the core.
"""
from __future__ import annotations

from trms_common.parameters import RT_PROCESS_PRIORITY, Param
from trms_common.source_parameters import (GATE_PARAMETERS, RT_PRIORITY, RUN_PARAMETERS,
                                           SAFETY_PARAMETERS)

RUN, PLANT, SAFETY = ('run',), ('plant',), ('safety',)
# the model without / with Coulomb friction and the cross-reaction lag (docs/plant.md)
FIDELITIES = ('seed', 'full')
DEFAULT_COUNTS_PER_TURN = 4096      # the plant's encoders by default (the Feedback rig's)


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
    Param('counts_per_turn', DEFAULT_COUNTS_PER_TURN,
          'encoder counts per turn; 0 disables quantization', low=0, scenario=PLANT),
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
    # The scenario's top-level faults: block, its encoders' kinds (docs/hardware.md, Faults)
    Param('faults', '', 'encoder faults, a list, e.g. "[{kind: encoder_glitch, t0: 2.0, axis: '
          'pitch, counts: 300}]": the scenario\'s faults block (trms_interface.faults)',
          yaml=True),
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
