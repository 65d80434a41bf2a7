"""One declaration per node parameter (no ROS import).

A node's parameters are a tuple of :class:`Param`: name, default (which also gives the type),
description, unit, range or choices, and whether it may change while the node runs. From
that one tuple come

- the node's declarations (:func:`trms_common.ros_parameters.declare_parameters`): a
  ``ParameterDescriptor`` with the description and unit, ``FloatingPointRange`` /
  ``IntegerRange``, the constraint in words and ``read_only`` for the start-up parameters,
  so that ``ros2 param describe`` tells a user what a parameter is and what it takes;
- the checks of a start-up value and of a live change (:meth:`Param.check`), one wording for
  both (:func:`trms_common.ros_parameters.watch_parameters`);
- the documented YAML of the node (:func:`document`; ``trms params NODE`` prints it, and
  ``config/plant.yaml`` is that output);
- for the parameters a scenario may set (``scenario``: the section of the scenario that holds
  the key), the scenario-to-parameters translation (:func:`scenario_params`) and the keys a
  scenario's section accepts (:func:`scenario_keys`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

import yaml

from .config import ConfigError

# where a scenario keeps a parameter: its top level, and its blocks of those names
SECTIONS = ('run', 'plant', 'safety', 'bridge', 'controller', 'estimator')


@dataclass(frozen=True)
class Param:
    """One node parameter.

    Attributes
    ----------
    name, default, description : as declared; the default's type is the parameter's type
        (bool, int, float, str, or a list of numbers).
    unit : shown after the description (``rad``, ``V``, ``s``, ...).
    low, high : bounds (inclusive; ``above`` makes ``low`` exclusive: ``> 0``).
    choices : the allowed values of a string parameter.
    refused : values a user may try that are not offered, each with the reason (string
        parameters: the error gives it).
    length : the allowed lengths of a list parameter.
    live : may change while the node runs (otherwise read-only after start-up).
    scenario : the scenario sections that may hold this key (``run``: the scenario's top
        level, ``plant``, ``safety``, ``bridge``, ``controller``, ``estimator``; where two
        do, the later one wins), or () for a parameter the launcher sets.
    yaml : the parameter holds the YAML text (flow style) of the scenario's value.
    """

    name: str
    default: Any
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    above: bool = False
    choices: tuple = ()
    refused: Mapping | None = None
    length: tuple = ()
    live: bool = False
    scenario: tuple = ()
    yaml: bool = False

    def __post_init__(self):
        if isinstance(self.scenario, str) or set(self.scenario) - set(SECTIONS):
            raise ValueError(f'{self.name}: scenario sections {self.scenario!r}')
        self.check(self.default)            # a declaration whose default it refuses is a bug

    @property
    def kind(self) -> type:
        """The parameter's type (list for a list of numbers)."""
        return type(self.default) if not isinstance(self.default, tuple) else list

    def constraint(self) -> str:
        """The accepted values in words ('' when any value of the type is)."""
        if self.choices:
            return 'one of ' + ', '.join(map(str, self.choices))
        parts = []
        if self.kind is list:
            n = ' or '.join(map(str, self.length)) if self.length else 'any number of'
            parts.append(f'{n} numbers')
        if self.low is not None and self.high is not None and not self.above:
            parts.append(f'in [{self.low:g}, {self.high:g}]')
        else:
            if self.low is not None:
                parts.append(f'{">" if self.above else ">="} {self.low:g}')
            if self.high is not None:
                parts.append(f'<= {self.high:g}')
        if self.yaml:
            parts.append('YAML text')
        return ', '.join(parts)

    def text(self) -> str:
        """Description with the unit: the descriptor's description and the YAML comment."""
        return f'{self.description} [{self.unit}]' if self.unit else self.description

    def check(self, value: Any) -> Any:
        """The value in the parameter's type, or a :class:`ConfigError` naming the parameter.
        An integer is a valid float (YAML writes 1000 for 1000.0)."""
        kind, name = self.kind, self.name
        if kind is bool:
            if not isinstance(value, bool):
                raise ConfigError(f'{name}: expected true or false, got {value!r}')
            return value
        if kind is str:
            if not isinstance(value, str):
                wanted = f'one of {", ".join(self.choices)}' if self.choices else 'a string'
                raise ConfigError(f'{name}: expected {wanted}, got {value!r}')
            if self.refused and value in self.refused:
                raise ConfigError(f'{name}: {value} is not offered: {self.refused[value]}')
            if self.choices and value not in self.choices:
                raise ConfigError(f'{name}: expected one of {", ".join(self.choices)}, '
                                  f'got {value!r}')
            if self.yaml:
                parse_yaml(value, name)
            return value
        if kind is list:
            if not isinstance(value, (list, tuple)):
                raise ConfigError(f'{name}: expected a list of numbers, got {value!r}')
            if self.length and len(value) not in self.length:
                raise ConfigError(f'{name}: expected {self.constraint()}, got {len(value)}')
            return [self._number(v, f'{name}[{i}]', float) for i, v in enumerate(value)]
        return self._number(value, name, kind)

    def _number(self, value, name, kind):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f'{name}: expected a number, got {value!r}')
        if kind is int:
            if isinstance(value, float):
                if not value.is_integer():
                    raise ConfigError(f'{name}: expected an integer, got {value!r}')
                value = int(value)
        else:
            value = float(value)
            if not math.isfinite(value):
                raise ConfigError(f'{name}: must be finite, got {value}')
        # the bounds hold for a number and for each number of a list
        low_ok = self.low is None or value > self.low or (value == self.low and not self.above)
        if not low_ok or (self.high is not None and value > self.high):
            raise ConfigError(f'{name}: expected {self.constraint()}, got {value!r}')
        return value

    def from_scenario(self, value: Any) -> Any:
        """A scenario's value as this parameter's value (YAML text for ``yaml`` ones)."""
        if self.yaml:
            if value in (None, '', {}, []):
                return ''
            return value if isinstance(value, str) else _flow(value)
        return self.check(value)

    def to_config(self, value: Any) -> Any:
        """The parameter's value as the core reads it (the YAML text parsed)."""
        if self.yaml:
            return parse_yaml(value, self.name) if value.strip() else None
        return list(value) if self.kind is list else value


def parse_yaml(text: str, name: str):
    """``text`` parsed as YAML (None if blank); ConfigError ``NAME: not valid YAML: ...``."""
    try:
        return yaml.safe_load(text) if text.strip() else None
    except yaml.YAMLError as exc:
        raise ConfigError(f'{name}: not valid YAML: {str(exc).splitlines()[0]}') from None


def _flow(value: Any) -> str:
    text = yaml.safe_dump(value, default_flow_style=True, sort_keys=False,
                          width=float('inf')).strip()
    return text[:-4].strip() if text.endswith('\n...') else text


def by_name(table: Iterable[Param]) -> dict:
    """The table's declarations by name."""
    return {p.name: p for p in table}


def defaults(table: Iterable[Param]) -> dict:
    """Each parameter's default, by name."""
    return {p.name: (list(p.default) if p.kind is list else p.default) for p in table}


def scenario_keys(table: Iterable[Param], section: str) -> tuple:
    """The keys a scenario's ``section`` may hold (the parameters that come from it)."""
    return tuple(p.name for p in table if section in p.scenario)


def scenario_params(table: Iterable[Param], sections: Mapping[str, Mapping]) -> dict:
    """Node parameters from a scenario: each parameter whose section (``sections[name]``: a
    mapping of the keys the scenario gives) holds its key."""
    out = {}
    for p in table:
        for section in p.scenario:
            given = sections.get(section)
            if given is not None and p.name in given:
                out[p.name] = p.from_scenario(given[p.name])
    return out


def config_values(table: Iterable[Param], values: Mapping[str, Any], section: str) -> dict:
    """The values of ``section``'s parameters (node parameter values) as the scenario's
    section would give them: what the cores read (the inverse of :func:`scenario_params`)."""
    out = {}
    for p in table:
        if section in p.scenario:
            v = p.to_config(values[p.name])
            if v is not None:
                out[p.name] = v
    return out


def document(table: Iterable[Param], node: str, header: Iterable[str] = ()) -> str:
    """The node's parameter YAML with every default, each under a comment (description,
    unit, accepted values, live or not): a ``--params-file`` that changes nothing."""
    lines = [f'# {h}'.rstrip() for h in header]
    lines += [f'{node}:', '  ros__parameters:']
    for p in table:
        value = _flow(list(p.default) if p.kind is list else p.default)
        if p.kind is str and p.default == '':
            value = '""'
        notes = [p.text()] + [n for n in (p.constraint(), 'live' if p.live else '') if n]
        lines += [f'    # {"; ".join(notes)}', f'    {p.name}: {value}']
    return '\n'.join(lines) + '\n'


# Declared by several nodes.
SYNC_MODES = ('auto', 'exact', 'latest')     # how a node pairs its inputs (pairing.sync_mode)
START_DELAY_S = 2.0     # wall seconds between a start gate opening and the first message
RT_PROCESS_PRIORITY = Param('rt_process_priority', 0, 'SCHED_FIFO priority of every thread of '
                            'the node, if the system permits it (0: normal scheduling)',
                            low=0, high=99)
