"""Plant parameters and configuration: dataclasses, YAML loading and validation.

No ROS import here: the in-process engine, the tests and the nodes share these objects.
Every loader raises :class:`ConfigError` with a one-line, human-readable reason.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Mapping

from trms_common.config import (ConfigError, Limits, as_float, check_keys,  # noqa: F401
                                config_dir, load_yaml)

# FIDELITIES re-exported: the model's variants, declared with the plant's parameters
from .node_parameters import DEFAULT_COUNTS_PER_TURN, FIDELITIES, PLANT_PARAMETERS  # noqa: F401

PARAMETER_NAMES = (
    'I1', 'I2', 'a1', 'b1', 'a2', 'b2', 'Mg', 'B1psi', 'B2psi', 'B1phi', 'B2phi', 'Kgy',
    'K1', 'K2', 'T11', 'T10', 'T21', 'T20', 'Tp', 'T0', 'Kc', 'H')

# Parameters that must be strictly positive for the model to make sense (inertias, time
# constants, gains, gravity moment); the others must merely be finite (a1 may be 0, Kc < 0).
_POSITIVE = ('I1', 'I2', 'Mg', 'K1', 'K2', 'T11', 'T10', 'T21', 'T20', 'Tp')
_NON_NEGATIVE = ('a1', 'b1', 'a2', 'b2', 'B1psi', 'B2psi', 'B1phi', 'B2phi', 'Kgy', 'T0', 'H')


@dataclass(frozen=True)
class PlantParams:
    """Physical parameters of the TRMS (units in ``config/plant/seed.yaml``)."""

    name: str
    I1: float
    I2: float
    a1: float
    b1: float
    a2: float
    b2: float
    Mg: float
    B1psi: float
    B2psi: float
    B1phi: float
    B2phi: float
    Kgy: float
    K1: float
    K2: float
    T11: float
    T10: float
    T21: float
    T20: float
    Tp: float
    T0: float
    Kc: float
    H: float

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str = 'parameters') -> 'PlantParams':
        """Validate a mapping of parameter names to numbers."""
        if not isinstance(data, Mapping):
            raise ConfigError(f'{where}: expected a mapping of parameter names to numbers')
        check_keys(data, ('name',) + PARAMETER_NAMES, where)
        missing = [n for n in PARAMETER_NAMES if n not in data]
        if missing:
            raise ConfigError(f'{where}: missing parameter(s) {", ".join(missing)}')
        values = {}
        for n in PARAMETER_NAMES:
            if n in _POSITIVE:
                values[n] = as_float(data[n], f'{where}.{n}', minimum=0.0, strict_min=True)
            elif n in _NON_NEGATIVE:
                values[n] = as_float(data[n], f'{where}.{n}', minimum=0.0)
            else:
                values[n] = as_float(data[n], f'{where}.{n}')
        return cls(name=str(data.get('name', where)), **values)

    def perturbed(self, relative: Mapping[str, float]) -> 'PlantParams':
        """Copy with each named parameter multiplied by ``1 + relative[name]``."""
        check_keys(relative, PARAMETER_NAMES, 'perturbation')
        changes = {}
        for n, r in relative.items():
            r = as_float(r, f'perturbation.{n}', minimum=-0.9, maximum=10.0)
            changes[n] = getattr(self, n) * (1.0 + r)
        return replace(self, name=f'{self.name}+perturbed', **changes)

    def varied(self) -> tuple:
        """The parameters a relative perturbation changes: the non-zero ones."""
        return tuple(n for n in PARAMETER_NAMES if getattr(self, n) != 0.0)

    def as_dict(self) -> dict:
        """The parameters by name (the set's name included)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def load_parameter_set(name_or_path: str) -> PlantParams:
    """Load a parameter set by name (``seed``, ``feedback_33_949``) or by YAML file path."""
    if not isinstance(name_or_path, str) or not name_or_path:
        raise ConfigError(f'parameter_set: expected a name or a file path, got {name_or_path!r}')
    p = Path(name_or_path)
    if p.suffix not in ('.yaml', '.yml'):
        folder = config_dir('trms_plant') / 'plant'
        p = folder / f'{name_or_path}.yaml'
        if not p.is_file():
            known = sorted(f.stem for f in folder.glob('*.yaml'))
            raise ConfigError(f'parameter_set: unknown set {name_or_path!r}; '
                              f'known: {", ".join(known) or "none found"}')
    return PlantParams.from_mapping(load_yaml(p), where=f'parameter_set {p.stem}')


@dataclass(frozen=True)
class SensorConfig:
    """Encoder model: quantization step from counts per turn, optional Gaussian noise (rad)."""

    counts_per_turn: int = DEFAULT_COUNTS_PER_TURN
    noise_std: float = 0.0

    @property
    def device_counts(self) -> int:
        """Counts per turn as a device counts them (an emulated rig's encoders, an encoder
        fault's counts): the plant's, or :data:`DEFAULT_COUNTS_PER_TURN` where it does not
        quantize."""
        return self.counts_per_turn if self.counts_per_turn > 0 else DEFAULT_COUNTS_PER_TURN

    @property
    def quantum(self) -> float:
        """Angle of one encoder count (rad); 0 means no quantization."""
        return 2.0 * math.pi / self.counts_per_turn if self.counts_per_turn > 0 else 0.0


@dataclass(frozen=True)
class PlantConfig:
    """Everything the plant core needs besides its random generator.

    Attributes
    ----------
    params : PlantParams
        Physical parameters (already perturbed if a perturbation was asked for).
    fidelity : str
        ``seed`` (the seed's static cross reaction, no Coulomb friction) or ``full``
        (cross-reaction lag and Coulomb friction).
    u_max : float
        Input clamp (V), applied inside the core as a last line of defence.
    pitch_stops, yaw_stops : Limits
        Mechanical stops (rad); at a stop the angle is held and the rate into the stop zeroed.
    sensor : SensorConfig
        Encoder model.
    disturbances : tuple
        :class:`trms_plant.disturbances.Disturbance` schedules.
    locked : str
        ``none``, ``pitch`` or ``yaw``: the locked axis is held at its initial angle.
    coulomb_velocity : float
        Velocity scale (rad/s) of the tanh regularisation of Coulomb friction.
    substeps : int
        RK4 sub-steps per control period.
    initial_state : tuple
        x0 = (psi, psi', phi, phi', tau1, tau2, M_R).
    perturbation_random : float
        Bound of a uniform relative perturbation drawn per parameter at each reset.
    dead_zone, voltage_offset : tuple of 2 floats
        The rotors' actuator imperfections (V): a motor voltage
        ``actuator(u + voltage_offset, dead_zone)`` (:func:`trms_plant.model.actuator`).
    encoder_offset : tuple of 2 floats
        Zero offsets of the pitch and yaw encoders (rad), added to the true angles.
    input_delay : int
        Transport delay of the voltages in whole periods.
    """

    params: PlantParams
    fidelity: str = 'seed'
    u_max: float = 2.5
    pitch_stops: Limits = field(default_factory=lambda: Limits(-1.2, 1.2))
    yaw_stops: Limits = field(default_factory=lambda: Limits(-3.0, 3.0))
    sensor: SensorConfig = field(default_factory=SensorConfig)
    disturbances: tuple = ()
    locked: str = 'none'
    coulomb_velocity: float = 1e-3
    substeps: int = 1
    initial_state: tuple = (0.0,) * 7
    perturbation_random: float = 0.0
    dead_zone: tuple = (0.0, 0.0)
    voltage_offset: tuple = (0.0, 0.0)
    encoder_offset: tuple = (0.0, 0.0)
    input_delay: int = 0

    @property
    def imperfect_actuator(self) -> bool:
        """Whether the voltages pass through a dead zone, an offset or a delay."""
        return (any(self.dead_zone) or any(self.voltage_offset)) or self.input_delay > 0

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None) -> 'PlantConfig':
        """Build from a plain mapping (a scenario's ``plant:`` block, or the plant node's
        parameters through :func:`trms_common.parameters.config_values`).

        The keys, their defaults and their checks are the plant parameters declared in
        :mod:`trms_plant.node_parameters` (section ``plant``); only what ties two keys
        together (a parameter set by name, stops in order, the disturbances) is checked here.
        """
        from .disturbances import parse_disturbances  # local: avoids an import cycle

        given = dict(data or {})
        declared = {p.name: p for p in PLANT_PARAMETERS if 'plant' in p.scenario}
        check_keys(given, declared, 'plant')
        v = {}
        for name, p in declared.items():
            if p.yaml:
                v[name] = given.get(name)
                continue
            try:
                v[name] = p.check(given.get(name, p.default))
            except ConfigError as exc:
                raise ConfigError(f'plant.{exc}') from None
        params = load_parameter_set(v['parameter_set'])
        if v['perturbation']:
            if not isinstance(v['perturbation'], Mapping):
                raise ConfigError('plant.perturbation: expected a mapping name: relative change')
            params = params.perturbed(v['perturbation'])
        x0 = tuple(v['initial_state'])
        return cls(
            params=params,
            fidelity=v['fidelity'],
            u_max=v['u_max'],
            pitch_stops=Limits.parse(v['pitch_stops'], 'plant.pitch_stops'),
            yaw_stops=Limits.parse(v['yaw_stops'], 'plant.yaw_stops'),
            sensor=SensorConfig(counts_per_turn=v['counts_per_turn'], noise_std=v['noise_std']),
            disturbances=parse_disturbances(v['disturbances'] or []),
            locked=v['locked'],
            coulomb_velocity=v['coulomb_velocity'],
            substeps=v['substeps'],
            initial_state=x0 + (0.0,) * (7 - len(x0)),
            perturbation_random=v['perturbation_random'],
            dead_zone=tuple(v['dead_zone']),
            voltage_offset=tuple(v['voltage_offset']),
            encoder_offset=tuple(v['encoder_offset']),
            input_delay=v['input_delay'],
        )
