"""The one declaration of a node parameter: its checks, its documented YAML, and the
scenario's translation both ways."""
import pytest
import yaml

from trms_common.config import ConfigError
from trms_common.parameters import (Param, config_values, defaults, document, scenario_keys,
                                    scenario_params)

TABLE = (
    Param('rate_hz', 1000.0, 'loop rate', 'Hz', low=1.0, high=20000.0, scenario=('run',)),
    Param('u_max', 2.5, 'clamp', 'V', low=0.0, above=True, live=True,
          scenario=('plant', 'safety')),
    Param('counts', 4096, 'counts per turn', low=0, scenario=('plant',)),
    Param('mode', 'lockstep', 'timing', choices=('lockstep', 'realtime')),
    Param('stops', [-1.2, 1.2], 'stops', 'rad', length=(2,), scenario=('plant',)),
    Param('latch', True, 'latch a fault'),
    Param('disturbances', '', 'schedules', yaml=True, scenario=('plant',)),
)
P = {p.name: p for p in TABLE}


def test_values_are_checked_in_the_declared_type_and_range():
    assert P['rate_hz'].check(500) == 500.0 and isinstance(P['rate_hz'].check(500), float)
    assert P['counts'].check(2048.0) == 2048 and isinstance(P['counts'].check(2048.0), int)
    assert P['stops'].check((-1, 1)) == [-1.0, 1.0]
    for name, bad, words in [('rate_hz', 0.5, 'in [1, 20000]'), ('u_max', 0.0, '> 0'),
                             ('counts', -1, '>= 0'), ('counts', 1.5, 'integer'),
                             ('mode', 'fast', 'one of lockstep, realtime'),
                             ('stops', [1.0], '2 numbers'), ('latch', 1, 'true or false'),
                             ('rate_hz', True, 'a number'), ('rate_hz', float('nan'), 'finite'),
                             ('disturbances', '[a, b', 'not valid YAML')]:
        with pytest.raises(ConfigError, match=name) as exc:
            P[name].check(bad)
        assert words in str(exc.value)


def test_a_declaration_that_refuses_its_own_default_is_an_error():
    with pytest.raises(ConfigError):
        Param('k', 0.0, 'gain', low=0.0, above=True)
    with pytest.raises(ValueError):
        Param('k', 1.0, 'gain', scenario='plant')       # a section name, not a tuple


def test_the_documented_yaml_parses_to_the_defaults_with_a_comment_per_parameter():
    text = document(TABLE, '/trms/x', ['header'])
    assert yaml.safe_load(text) == {'/trms/x': {'ros__parameters': defaults(TABLE)}}
    lines = text.splitlines()
    for p in TABLE:
        i = next(k for k, line in enumerate(lines) if line.strip().startswith(f'{p.name}:'))
        assert lines[i - 1].strip().startswith(f'# {p.text()}')
        assert ('live' in lines[i - 1]) == p.live


def test_scenario_sections_translate_to_parameters_and_back():
    assert scenario_keys(TABLE, 'plant') == ('u_max', 'counts', 'stops', 'disturbances')
    assert scenario_keys(TABLE, 'safety') == ('u_max',)
    plant = {'u_max': 2, 'counts': 1024, 'stops': [-1, 1],
             'disturbances': [{'channel': 'd3a', 't0': 5.0}]}
    params = scenario_params(TABLE, {'run': {'rate_hz': 500}, 'plant': plant,
                                     'safety': {'u_max': 1.5}})
    assert params == {'rate_hz': 500.0, 'u_max': 1.5, 'counts': 1024, 'stops': [-1.0, 1.0],
                      'disturbances': '[{channel: d3a, t0: 5.0}]'}
    back = config_values(TABLE, dict(defaults(TABLE), **params), 'plant')
    assert back == dict(plant, u_max=1.5, stops=[-1.0, 1.0])
    with pytest.raises(ConfigError, match='counts'):
        scenario_params(TABLE, {'plant': {'counts': -3}})


def test_a_refused_value_is_refused_with_its_reason():
    p = Param('law', 'a', 'law', choices=('a', 'b'), refused={'c': 'c diverges'})
    assert p.check('b') == 'b'
    with pytest.raises(ConfigError, match=r'^law: c is not offered: c diverges$'):
        p.check('c')
    with pytest.raises(ConfigError, match="expected one of a, b, got 'd'"):
        p.check('d')
