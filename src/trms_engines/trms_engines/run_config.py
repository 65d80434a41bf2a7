"""One run's configuration, validated once (no ROS import, no scenario).

A scenario file is read and checked by ``trms_bringup.scenario``, which builds this record
from it once; the engines (:mod:`.engine`, :mod:`.batch`) take nothing else. Each part is the
configuration its core is built from: the plant's :class:`~trms_plant.params.PlantConfig`, the
supervisor's :class:`~trms_interface.safety.SafetyConfig`, the controller's
:class:`~trms_control.laws.ControllerConfig`, the estimator's
:class:`~trms_estimation.estimator.EstimatorConfig`, the encoders' faults; the reference and
the open-loop profile are their blocks as validated (the generators are built from them by
the engine, :class:`~trms_control.reference.Reference` and
:class:`~trms_control.excitation.Excitation`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from trms_control.laws import ControllerConfig
from trms_estimation.estimator import EstimatorConfig
from trms_plant.params import PlantConfig
from trms_interface.safety import SafetyConfig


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
