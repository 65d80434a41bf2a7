"""Scenario YAML: the one description that drives graph runs, in-process runs and launch files.

A scenario names the run's length, rate and seed, the plant (any key of
:meth:`trms_plant.params.PlantConfig.from_mapping`), the safety limits, and what drives the
plant. Loading validates everything up front, so a bad scenario is a one-line error before any
process starts. :mod:`trms_bringup.graph_spec` turns it into the nodes' parameters and the
graph's processes: the graph launcher and the ROS launch file both call it, so they cannot
disagree.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping


from trms_bridge.node_parameters import BRIDGE_PARAMETERS
from trms_common.config import ConfigError, check_keys, load_yaml, scenario_path
from trms_common.parameters import scenario_keys, scenario_params
from trms_engines.run_config import RunConfig
from trms_plant.params import PlantConfig
from trms_interface.faults import ENCODER_KINDS, LINK_KINDS
from trms_interface.safety import SafetyConfig

DEFAULT_SCENARIO = 'case41_step_disturbance'
RT_PRIORITY = 10                 # SCHED_FIFO priority of a realtime graph's sampling thread
EMULATOR = 'emulator'            # bridge.port: the device emulator on a pty, run with the graph
EMULATOR_LINK = '/tmp/trms-rig-emulator'    # its port when the launch file starts it
BRIDGE_KEYS = ('port', 'calibration', 'emulator') + scenario_keys(BRIDGE_PARAMETERS, 'bridge')
EMULATOR_KEYS = ('pitch_offset', 'yaw_sign', 'watchdog_ms', 'device', 'audit')


@dataclass
class Scenario:
    """A validated scenario (see ``config/scenarios/*.yaml``)."""

    name: str
    path: Path | None
    duration: float
    rate_hz: float
    seed: int
    plant: dict
    safety: dict
    open_loop: list | dict = field(default_factory=list)
    description: str = ''
    reference: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    estimator: dict = field(default_factory=dict)
    bridge: dict = field(default_factory=dict)
    faults: list = field(default_factory=list)
    _config: RunConfig | None = field(default=None, repr=False, compare=False)

    @property
    def config(self) -> RunConfig:
        """The run's configuration, built once when the scenario was validated: what the
        engines take (:class:`trms_engines.run_config.RunConfig`)."""
        if self._config is None:
            raise ConfigError(f'{self.name}: not validated (load_scenario or '
                              'scenario_from_mapping build it)')
        return self._config

    @property
    def sections(self) -> dict:
        """The scenario's sections that node parameters come from (trms_common.parameters):
        its top level (``run``) and its blocks."""
        return {'run': {'rate_hz': self.rate_hz, 'duration': self.duration, 'seed': self.seed},
                'plant': self.plant, 'safety': self.safety, 'bridge': self.bridge}

    @property
    def on_rig(self) -> bool:
        """Through the hardware bridge (a real rig or the device emulator), not the plant node."""
        return bool(self.bridge)

    @property
    def emulated(self) -> bool:
        """Through the device emulator (``bridge: {port: emulator}``)."""
        return self.bridge.get('port') == EMULATOR

    @property
    def source(self) -> str:
        """The state the controller sees: ``truth``, ``observer`` or ``ured``."""
        return self.controller.get('source', 'truth') if self.controller else 'truth'

    def estimator_config(self):
        """The estimator core's configuration: ``config/estimation.yaml`` under the scenario's
        block, the controller's source by default (closed loop; None in open loop)."""
        return self.config.estimator

    @property
    def closed_loop(self) -> bool:
        """Whether a controller drives the plant (else an open-loop profile)."""
        return bool(self.controller)

    @property
    def dt(self) -> float:
        """The period (s): the configuration's."""
        return self.config.dt

    @property
    def steps(self) -> int:
        """The run's samples: the configuration's (duration times rate)."""
        return self.config.steps

    def plant_config(self) -> PlantConfig:
        """The plant core's configuration from the plant block."""
        return self.config.plant

    def safety_config(self) -> SafetyConfig:
        """The safety supervisor's limits: the declarations' defaults under the plant and safety
        blocks."""
        return self.config.safety

    def reference_core(self):
        """The reference generators of the reference block."""
        from trms_control.reference import Reference
        return Reference(self.reference)

    def controller_config(self):
        """The controller core's configuration from the controller block (the plant's clamp
        unless the block gives one; None in open loop)."""
        return self.config.controller

    @property
    def excitation(self):
        """The open-loop voltage profile (:class:`trms_control.excitation.Excitation`), built
        once; ``reset()`` it before a run."""
        if getattr(self, '_excitation', None) is None:
            from trms_control.excitation import Excitation
            self._excitation = Excitation(self.open_loop)
        return self._excitation

    def voltage(self, t: float, y=None) -> tuple:
        """Open-loop voltages at ``t`` for the measured angles ``y``
        (:meth:`trms_control.excitation.Excitation.voltage`)."""
        return self.excitation.voltage(t, y)


def run_scenario(scn: Scenario, **kw):
    """The scenario run once in process (:func:`trms_engines.engine.run_once` of its
    configuration): the :class:`~trms_engines.engine.RunResult`."""
    from trms_engines.engine import run_once
    return run_once(scn.config, **kw)


def load_scenario(name_or_path: str | None = None, *, law: str | None = None,
                  gains: str | None = None, **overrides) -> Scenario:
    """Load and validate a scenario; ``overrides`` (duration, seed) replace its values,
    ``law`` the controller's law and ``gains`` (a gain file in ``config/controllers`` form,
    e.g. one ``trms tune`` wrote) the gains it sets."""
    path = scenario_path(name_or_path or DEFAULT_SCENARIO)
    data = load_yaml(path)
    for flag, value in (('--law', law), ('--gains', gains)):
        if value is not None and (not isinstance(data, Mapping) or not data.get('controller')):
            raise ConfigError(f'{path.name}: {flag} needs a closed-loop scenario')
    if law is not None:
        data = dict(data, controller=dict(data['controller'], law=law))
    if gains is not None:
        data = dict(data, controller=with_gain_file(data['controller'], gains))
    return scenario_from_mapping(data, path=path, **overrides)


def scenario_mapping(scn: Scenario) -> dict:
    """A scenario as the mapping its YAML would hold (with any overrides it was loaded with)."""
    d = {'name': scn.name, 'description': scn.description, 'duration': scn.duration,
         'rate_hz': scn.rate_hz, 'seed': scn.seed, 'plant': copy.deepcopy(scn.plant),
         'safety': copy.deepcopy(scn.safety), 'reference': copy.deepcopy(scn.reference),
         'controller': copy.deepcopy(scn.controller), 'estimator': copy.deepcopy(scn.estimator)}
    if scn.open_loop:
        d['open_loop'] = (copy.deepcopy(scn.open_loop) if isinstance(scn.open_loop, Mapping)
                          else [list(r) for r in scn.open_loop])
    if scn.bridge:
        d['bridge'] = copy.deepcopy(scn.bridge)
    if scn.faults:
        d['faults'] = copy.deepcopy(scn.faults)
    return {k: v for k, v in d.items() if v not in ({}, '')}


def study_document(scenario: str, *, law: str | None = None, duration: float | None = None,
                   gains: str | None = None, source: str | None = None) -> dict:
    """The scenario document a study (``trms_studies``) starts from: the scenario loaded with
    its command line's overrides (``source``: the state the controller sees)."""
    from trms_common.sources import check_source
    scn = load_scenario(scenario, law=law, duration=duration, gains=gains)
    d = scenario_mapping(scn)
    if source is not None:
        if not scn.closed_loop:
            raise ConfigError(f'{scn.name}: --source needs a closed-loop scenario')
        d['controller']['source'] = check_source(source, '--source')
        scenario_from_mapping(d, path=scn.path)
    return d


def with_gain_file(controller: Mapping, gain_file: str) -> dict:
    """A ``controller:`` block with the gains of ``gain_file`` over its own ``gains``."""
    from trms_control.params import merge_gains, read_gain_file
    p = Path(gain_file)
    if not p.is_file():
        raise ConfigError(f'--gains {gain_file}: no such file')
    return dict(controller, gains=merge_gains(controller.get('gains') or {},
                                              read_gain_file(p), str(p)))


def scenario_from_mapping(data: Mapping[str, Any], path: Path | None = None,
                          **overrides) -> Scenario:
    """A validated :class:`Scenario` from a mapping (a YAML's content), ``overrides`` (law,
    duration, ...) applied; a ConfigError naming the file and the key otherwise. The run's
    blocks are checked once into its :class:`~trms_engines.run_config.RunConfig`
    (:meth:`~trms_engines.run_config.RunConfig.from_mapping`); the bridge block and where
    each fault can be injected here."""
    where = path.name if path else 'scenario'
    if isinstance(data, Mapping):
        data = dict(data)
        data.update({k: v for k, v in overrides.items() if v is not None})
        data.setdefault('name', path.stem if path else 'scenario')
    config = RunConfig.from_mapping(data, where)
    scn = Scenario(
        name=config.name, path=path, duration=config.duration, rate_hz=config.rate_hz,
        seed=config.seed, plant=dict(data.get('plant') or {}),
        safety=dict(data.get('safety') or {}), open_loop=config.open_loop,
        description=str(data.get('description', '')).strip(),
        reference=dict(data.get('reference') or {}),
        controller=dict(data.get('controller') or {}),
        estimator=dict(data.get('estimator') or {}),
        bridge=dict(data.get('bridge') or {}),
        faults=copy.deepcopy(data.get('faults') or []), _config=config)
    try:
        if scn.bridge:
            _check_bridge(scn)
        _check_faults(scn)
    except ConfigError as exc:
        raise ConfigError(f'{where}: {exc}') from None
    return scn


def _check_faults(scn: Scenario) -> None:
    """The ``faults:`` list: each entry checked (:func:`trms_interface.faults.parse_faults`).
    The device emulator injects every kind; the simulated plant (node or engine) the encoders'
    alone, since it has no link; a real rig's faults are its own."""
    faults = scn.config.faults
    if not faults or scn.emulated:
        return
    if scn.on_rig:
        raise ConfigError(f'faults: injected by the device emulator; give bridge: {{port: '
                          f'{EMULATOR}}} (a real rig\'s faults are its own)')
    link = sorted({f.kind for f in faults if f.kind in LINK_KINDS})
    if link:
        raise ConfigError(f'faults: {", ".join(link)} need a link and a device; give bridge: '
                          f'{{port: {EMULATOR}}} (the simulated plant takes '
                          f'{" and ".join(ENCODER_KINDS)} alone)')


def _check_bridge(scn: Scenario) -> None:
    from trms_bridge.calibration import Calibration
    b = scn.bridge
    check_keys(b, BRIDGE_KEYS, 'bridge')
    if not isinstance(b.get('port'), str) or not b['port']:
        raise ConfigError(f'bridge.port: a serial port path or {EMULATOR!r} is required')
    Calibration.from_mapping(b.get('calibration'), 'bridge.calibration')
    scenario_params(BRIDGE_PARAMETERS, scn.sections)     # each value checked by its declaration
    if b.get('emulator') is not None:
        if not scn.emulated:
            raise ConfigError(f'bridge.emulator: only with port: {EMULATOR}')
        check_keys(b['emulator'], EMULATOR_KEYS, 'bridge.emulator')
    if scn.controller and scn.source == 'truth':
        raise ConfigError('controller.source: a rig has no true state; use observer or ured')
