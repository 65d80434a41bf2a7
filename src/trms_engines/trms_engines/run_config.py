"""One run's configuration, validated once (no ROS import, no scenario object).

:meth:`RunConfig.from_mapping` checks a scenario document's run blocks (its top level, plant,
safety, reference, open-loop profile, controller, estimator, faults) and builds this record
from them, once; the engines (:mod:`.engine`, :mod:`.batch`) and the studies take nothing else.
``trms_bringup.scenario`` adds what only a graph needs (the bridge block, where a fault can be
injected, the file's path). Each part is the configuration its core is built from: the
plant's :class:`~trms_plant.params.PlantConfig`, the supervisor's
:class:`~trms_interface.safety.SafetyConfig`, the controller's
:class:`~trms_control.laws.ControllerConfig`, the estimator's
:class:`~trms_estimation.estimator.EstimatorConfig`, the encoders' faults; the reference and
the open-loop profile are their blocks as validated (the generators are built from them by
the engine, :class:`~trms_control.reference.Reference` and
:class:`~trms_control.excitation.Excitation`).
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any, Mapping

from trms_common.config import ConfigError, as_float, check_keys
from trms_common.parameters import scenario_keys, scenario_params
from trms_common.source_parameters import SAFETY_PARAMETERS
from trms_common.sources import is_estimated
from trms_control.excitation import Excitation
from trms_control.laws import ControllerConfig
from trms_control.params import controller_config
from trms_control.reference import Reference
from trms_estimation.estimator import EstimatorConfig, estimator_config
from trms_plant.params import PlantConfig
from trms_interface.faults import parse_faults
from trms_interface.safety import SafetyConfig

# the top-level keys of a scenario document (``bridge`` and ``faults`` are a graph's too)
DOCUMENT_KEYS = ('name', 'description', 'duration', 'rate_hz', 'seed', 'plant', 'safety',
                 'open_loop', 'reference', 'controller', 'estimator', 'bridge', 'faults')
SAFETY_KEYS = scenario_keys(SAFETY_PARAMETERS, 'safety')


@dataclass(frozen=True)
class RunConfig:
    """What an engine runs.

    Attributes
    ----------
    name : str
        The run's name (the scenario's).
    duration : float
        Length of the run (s).
    rate_hz : float
        Sampling rate (Hz): the period is ``1 / rate_hz``.
    seed : int
        Seed of the plant's random generator (encoder noise, gusts).
    plant : PlantConfig
        The simulated plant.
    safety : SafetyConfig
        The safety supervisor's limits.
    reference : dict
        The reference block, validated (axis -> segments).
    controller : ControllerConfig or None
        The controller; None for an open-loop run.
    estimator : EstimatorConfig or None
        The estimator (closed loop; None in open loop), which runs when ``source`` is
        ``observer`` or ``ured``.
    source : str
        The state the controller sees: ``truth``, ``observer`` or ``ured``.
    open_loop : list or dict
        The open-loop voltage profile, validated (rows, or rotor blocks); empty in closed loop.
    faults : tuple
        The encoders' faults (:class:`trms_interface.faults.Fault`).
    on_rig : bool
        Whether the scenario runs through a bridge (an engine then simulates its plant block;
        the batch engine refuses it).
    """

    name: str
    duration: float
    rate_hz: float
    seed: int
    plant: PlantConfig
    safety: SafetyConfig
    reference: dict = field(default_factory=dict)
    controller: ControllerConfig | None = None
    estimator: EstimatorConfig | None = None
    source: str = 'truth'
    open_loop: list | dict = field(default_factory=list)
    faults: tuple = ()
    on_rig: bool = False

    @property
    def closed_loop(self) -> bool:
        """Whether a controller drives the plant (else the open-loop profile)."""
        return self.controller is not None

    @property
    def dt(self) -> float:
        """The period (s)."""
        return 1.0 / self.rate_hz

    @property
    def steps(self) -> int:
        """The run's samples: duration times rate."""
        return int(round(self.duration * self.rate_hz))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str = 'scenario') -> 'RunConfig':
        """The run of a scenario document (a YAML's content), every block checked; a
        ConfigError that begins with ``where`` (the file's name) and names the key otherwise.

        Parameters
        ----------
        data : Mapping
            The document: ``name``, ``duration`` (s, default 10), ``rate_hz`` (Hz, default
            1000), ``seed``, the ``plant``, ``safety``, ``reference``, ``open_loop``,
            ``controller``, ``estimator`` and ``faults`` blocks; a ``bridge`` block makes it a
            rig's run (:attr:`on_rig`), checked by the graph's launcher.
        where : str
            What the errors name first.
        """
        if not isinstance(data, Mapping):
            raise ConfigError(f'{where}: expected a mapping at the top level')
        check_keys(data, DOCUMENT_KEYS, where)
        seed = data.get('seed', 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f'{where}: seed: expected an integer >= 0, got {seed!r}')
        plant = dict(data.get('plant') or {})
        safety = dict(data.get('safety') or {})
        check_keys(safety, SAFETY_KEYS, f'{where}: safety')
        open_loop = data.get('open_loop') or []
        excitation = Excitation(open_loop, f'{where}: open_loop')      # checked here
        if not isinstance(open_loop, Mapping):
            open_loop = excitation.rows
        duration = as_float(data.get('duration', 10.0), f'{where}: duration', minimum=0.0,
                            strict_min=True)
        rate_hz = as_float(data.get('rate_hz', 1000.0), f'{where}: rate_hz', minimum=1.0,
                           maximum=20000.0)
        controller = dict(data.get('controller') or {})
        if open_loop and controller:
            raise ConfigError(f'{where}: give either open_loop or controller, not both')
        source = controller.get('source', 'truth') if controller else 'truth'
        reference = dict(data.get('reference') or {})
        try:
            Reference(reference)                                # the reference block checked
            law = estimator = None
            if controller:
                law = controller_config(controller, plant=plant)
                spec = dict(data.get('estimator') or {})
                if is_estimated(source):
                    spec.setdefault('source', source)
                estimator = estimator_config(spec)
            return cls(
                name=str(data.get('name', 'scenario')), duration=duration, rate_hz=rate_hz,
                seed=seed, plant=PlantConfig.from_mapping(plant),
                safety=SafetyConfig.from_values(scenario_params(
                    SAFETY_PARAMETERS, {'plant': plant, 'safety': safety})),
                reference=copy.deepcopy(reference), controller=law, estimator=estimator,
                source=source, open_loop=copy.deepcopy(open_loop),
                faults=parse_faults(copy.deepcopy(data.get('faults') or [])),
                on_rig=bool(data.get('bridge')))
        except ConfigError as exc:
            raise ConfigError(f'{where}: {exc}') from None
