"""The estimator node's parameters, one declaration (no ROS import).

:data:`ESTIMATOR_PARAMETERS` is the node's table and :data:`GAINS` its gains' (one Param per
``group.axis.gain``, live, from :func:`gain_param`). The node's declarations, the keys a
scenario's ``estimator:`` block accepts (:data:`SCENARIO_KEYS`), their checks
(:func:`trms_estimation.estimator.estimator_config`), the scenario's translation to node
parameters and ``trms params estimator`` come from them; ``config/estimation.yaml`` gives the
defaults of the node's file (:func:`parameter_table`).
"""
from __future__ import annotations

from dataclasses import replace

from trms_common.config import ConfigError, as_float, config_dir, load_yaml
from trms_common.parameters import RT_PROCESS_PRIORITY, SYNC_MODES, Param, scenario_keys
from trms_common.sources import STATE_SOURCES
from trms_plant.params import FIDELITIES

NODE = '/trms/estimator'
ESTIMATE = ('estimator',)

ESTIMATOR_PARAMETERS = (
    Param('source', 'observer', 'observer, ured (+ rotor model) or truth (simulation only)',
          choices=STATE_SOURCES, scenario=ESTIMATE),
    Param('parameter_set', 'seed', 'model parameters: seed, feedback_33_949 or a YAML path',
          scenario=ESTIMATE),
    Param('model_fidelity', 'seed', 'model: seed, or full (cross-reaction lag)',
          choices=FIDELITIES, scenario=ESTIMATE),
    # The rig's actuator as identification finds it (trms identify's rig.yaml): the models
    # see the voltage each motor gets from the applied one (trms_plant.model.actuator).
    Param('dead_zone', [0.0, 0.0], 'dead zone of the main and tail rotor in the model\'s '
          'input', 'V', length=(2,), low=0.0, high=2.0, scenario=ESTIMATE),
    Param('voltage_offset', [0.0, 0.0], 'voltage offset of the main and tail rotor in the '
          'model\'s input', 'V', length=(2,), low=-2.0, high=2.0, scenario=ESTIMATE),
    Param('rate_hz', 1000.0, 'loop rate', 'Hz', low=1.0, high=20000.0, scenario=('run',)),
    Param('sync', 'auto', 'exact (applied command matched by stamp), latest, or auto (exact '
          'with sim time)', choices=SYNC_MODES),
    Param('start_subscribers', 0, 'estimate readers to wait for before subscribing to the '
          'inputs', low=0),
    RT_PROCESS_PRIORITY,
)

# The gains of each group, gain: (description, unit, low, high, low excluded, default when
# omitted: None = required). One declaration: estimator_config checks a scenario's and the
# YAML's gains with it, and the node declares its live gain parameters from it.
GAINS = {
    'ured': {'k1': ('URED gain k1 (about 1.5 sqrt(k2))', '', 0.0, None, True, None),
             'k2': ('URED gain k2 (> 2 L for |f\'\'| <= L)', '', 0.0, None, True, None),
             'mu': ('URED weight of the terms that make convergence uniform', '', 0.0, None,
                    False, 0.0),
             'rotor_gain': ('URED rate-innovation correction of the rotor model (0: open loop)',
                            '', 0.0, 1.0, False, 0.0)},
    'observer': {'lambda': ('observer error pole', 'rad/s', 0.0, None, True, None)},
}

# The keys of a scenario's estimator block: the table's, and the gain groups.
SCENARIO_KEYS = scenario_keys(ESTIMATOR_PARAMETERS, 'estimator') + tuple(GAINS)


def gain_param(group: str, axis: str, gain: str, value) -> Param:
    """The declaration of one estimator gain, live, with ``value`` as its default (checked:
    ConfigError naming ``group.axis.gain``)."""
    text, unit, low, high, above, _ = GAINS[group][gain]
    name = f'{group}.{axis}.{gain}'
    return Param(name, as_float(value, name), f'{text}, {axis}', unit, low=low, high=high,
                 above=above, live=True)


def load_estimation_yaml(path=None) -> dict:
    """The ``ros__parameters`` of ``config/estimation.yaml`` (the estimator node's file)."""
    p = path or config_dir('trms_estimation') / 'estimation.yaml'
    data = load_yaml(p)
    try:
        return dict(data[NODE]['ros__parameters'])
    except (TypeError, KeyError):
        raise ConfigError(f'{p}: expected "{NODE}: ros__parameters:" at the top') from None


def parameter_table(defaults: dict | None = None) -> tuple:
    """The node's parameters with the defaults of ``defaults`` (by default
    ``config/estimation.yaml``'s ``ros__parameters``), and a gain parameter for every gain it
    gives."""
    defaults = load_estimation_yaml() if defaults is None else defaults
    table = tuple(replace(p, default=defaults[p.name]) if p.name in defaults else p
                  for p in ESTIMATOR_PARAMETERS)
    return table + tuple(gain_param(group, axis, g, v)
                         for group in GAINS for axis, gains in defaults.get(group, {}).items()
                         for g, v in gains.items())
