"""The controller node's parameters, one declaration (no ROS import).

:data:`CONTROLLER_PARAMETERS` is the node's table: the ROS declarations, the keys a
scenario's ``controller:`` block accepts (:data:`SCENARIO_KEYS`, with ``gains``), their
checks and defaults (:func:`trms_control.params.controller_config`), the scenario's
translation to node parameters and ``trms params controller`` all come from it. The gains are
declared beside it from ``config/controllers/*.yaml`` (``law.axis.gain``, live:
``controller_node.parameter_table``). Adding a controller parameter is one
:class:`~trms_common.parameters.Param` here, and its use in the core.
"""
from __future__ import annotations

from trms_common.parameters import RT_PROCESS_PRIORITY, SYNC_MODES, Param, scenario_keys
from trms_common.sources import STATE_SOURCES
from trms_plant.params import FIDELITIES

from .laws import DECOUPLING, LAWS, REFUSED

CONTROL = ('controller',)

CONTROLLER_PARAMETERS = (
    Param('law', 'ismc', 'control law; a change switches bumplessly at the next sample',
          choices=LAWS, refused=REFUSED, live=True, scenario=CONTROL),
    Param('decoupling', 'cancel', 'cancel the cross-coupling, or treat it as disturbance',
          choices=DECOUPLING, scenario=CONTROL),
    Param('model_fidelity', 'seed', 'cross-reaction model used by the inversion',
          choices=FIDELITIES, scenario=CONTROL),
    Param('parameter_set', 'seed', 'model parameters of the inversion: seed, feedback_33_949 '
          'or a YAML path', scenario=CONTROL),
    # a scenario's plant clamp is the controller's too, unless its controller block says
    Param('u_max', 2.5, 'output clamp', 'V', low=0.0, high=24.0, above=True,
          scenario=('plant', 'controller')),
    Param('bumpless_tau', 0.5, 'decay time of the bumpless-transfer offset', 's', low=0.0,
          above=True, scenario=CONTROL),
    # The rig's actuator as identification finds it (trms identify's rig.yaml): the output
    # is the voltage that makes each motor see what the law asks for (docs/control.md).
    Param('dead_zone', [0.0, 0.0], 'dead zone of the main and tail rotor that the output '
          'compensates', 'V', length=(2,), low=0.0, high=2.0, scenario=CONTROL),
    Param('voltage_offset', [0.0, 0.0], 'voltage offset of the main and tail rotor that the '
          'output compensates', 'V', length=(2,), low=-2.0, high=2.0, scenario=CONTROL),
    Param('source', 'truth', 'state from truth (state/truth), or an estimator (observer, ured: '
          'state/estimate)', choices=STATE_SOURCES, scenario=CONTROL),
    Param('rate_hz', 1000.0, 'loop rate, for the integral states', 'Hz', low=1.0,
          high=20000.0, scenario=('run',)),
    Param('sync', 'auto', 'exact (stamp-matched reference), latest, or auto (exact with sim '
          'time)', choices=SYNC_MODES),
    RT_PROCESS_PRIORITY,
)

# The keys of a scenario's controller block: the table's, and the gain overrides.
SCENARIO_KEYS = scenario_keys(CONTROLLER_PARAMETERS, 'controller') + ('gains',)
