"""The estimator core: what the controller sees as the state, by ``source``.

- ``observer``: :class:`~trms_estimation.observer.NonlinearObserver` (angles, rates and rotor
  states corrected by output injection; M_R through its model).
- ``ured``: one :class:`~trms_estimation.ured.Ured` per angle for the angle and its rate, and the
  rotor model on the applied voltages for tau1, tau2 (and M_R): the seed's "URED with the rotor
  model". The rotor states are corrected by the one-step innovation of the URED's rate against
  the model's prediction, r = z1_(k+1) - (z1_k + h f(z0_k, z1_k, tau_k)), through the gain
  ``rotor_gain`` / (df/dtau): a reduced-order observer for tau (0: the rotor model open loop).
- ``truth``: nothing to estimate (simulation only); the node forwards the plant's truth.

``update(y, u_prev, h)`` takes the new angles and the voltage applied over the last period.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Mapping

from trms_common.config import ConfigError, check_keys
from trms_plant.linearization import make_output_derivatives
from trms_plant.dynamics import (cross_reaction_rate, rotor_lag_step, rotor_rates,
                                 static_cross_reaction)
from trms_plant.model import actuator
from trms_plant.params import PlantParams, load_parameter_set

from .node_parameters import (ESTIMATOR_PARAMETERS, GAINS, SCENARIO_KEYS, gain_param,
                              load_estimation_yaml)
from .observer import NonlinearObserver
from .ured import Ured

AXES = ('pitch', 'yaw')
# What the node's file (config/estimation.yaml) may hold besides a scenario's keys.
FILE_KEYS = SCENARIO_KEYS + ('rate_hz', 'use_sim_time')


@dataclass
class EstimatorConfig:
    """What the estimator needs (built by :func:`estimator_config`): the source, the model
    (parameters, fidelity), the gains per group and axis, and the rig's actuator (V, main and
    tail rotor) between the applied voltages and the model's input."""

    source: str
    params: PlantParams
    fidelity: str
    ured: dict                      # axis -> {k1, k2, mu, rotor_gain}
    observer: dict                  # axis -> {lambda}
    dead_zone: tuple
    voltage_offset: tuple

    @property
    def imperfect_actuator(self) -> bool:
        """Whether a dead zone or an offset stands between the applied voltages and the model."""
        return any(self.dead_zone) or any(self.voltage_offset)


def estimator_config(spec: Mapping[str, Any] | None = None, base: Mapping | None = None
                     ) -> EstimatorConfig:
    """``config/estimation.yaml`` overridden by ``spec`` (a scenario's ``estimator:`` block)."""
    merged = dict(base if base is not None else load_estimation_yaml())
    for k, v in (spec or {}).items():
        if k in ('ured', 'observer') and isinstance(v, Mapping):
            merged[k] = {a: dict(merged.get(k, {}).get(a, {}), **(g or {})) for a, g in
                         {**merged.get(k, {}), **v}.items()}
        else:
            merged[k] = v
    check_keys(merged, FILE_KEYS, 'estimator')
    v = {}
    for p in ESTIMATOR_PARAMETERS:
        if 'estimator' in p.scenario:
            try:
                v[p.name] = p.check(merged[p.name]) if p.name in merged else p.default
            except ConfigError as exc:
                raise ConfigError(f'estimator.{exc}') from None
    gains = {}
    for group, table in GAINS.items():
        gains[group] = {}
        for axis in AXES:
            given = dict(merged.get(group, {}).get(axis, {}))
            check_keys(given, table, f'estimator.{group}.{axis}')
            gains[group][axis] = {
                g: gain_param(group, axis, g, given.get(g, spec_[-1])).default
                for g, spec_ in table.items()}
    return EstimatorConfig(source=v['source'], params=load_parameter_set(v['parameter_set']),
                           fidelity=v['model_fidelity'], ured=gains['ured'],
                           observer=gains['observer'], dead_zone=tuple(v['dead_zone']),
                           voltage_offset=tuple(v['voltage_offset']))


class Estimator:
    """State estimate from the encoder angles and the applied voltages."""

    def __init__(self, config: EstimatorConfig):
        self.config = config
        c = config
        self.observer = NonlinearObserver(c.params, c.fidelity, (c.observer['pitch']['lambda'],
                                                                 c.observer['yaw']['lambda']))
        self.ureds = tuple(Ured(c.ured[a]['k1'], c.ured[a]['k2'], c.ured[a]['mu'])
                           for a in ('pitch', 'yaw'))
        self.rotor_gain = (c.ured['pitch']['rotor_gain'], c.ured['yaw']['rotor_gain'])
        self._derivs = None             # model terms, specialised on first use
        # the rig's actuator in front of the model, decided once (not per update: 1 kHz)
        self._actuator = config.imperfect_actuator
        self.reset()

    def retune(self, ured: Mapping, observer: Mapping) -> None:
        """New gains (``axis -> {gain: value}``, as in :class:`EstimatorConfig`, checked by
        :func:`estimator_config`) from the next update on; the estimates carry on."""
        self.config = replace(self.config, ured=dict(ured), observer=dict(observer))
        self.observer.retune((observer['pitch']['lambda'], observer['yaw']['lambda']))
        for u, a in zip(self.ureds, AXES):
            u.retune(ured[a]['k1'], ured[a]['k2'], ured[a]['mu'])
        self.rotor_gain = (ured['pitch']['rotor_gain'], ured['yaw']['rotor_gain'])

    def reset(self) -> None:
        """The observer, the UREDs and the rotor model back to their start."""
        self.observer.reset()
        for u in self.ureds:
            u.reset()
        self.rotor = (0.0, 0.0, 0.0)       # tau1, tau2, M_R of the open-loop rotor model
        self.x = (0.0,) * 7
        self.started = False

    def update(self, y, u_prev, h: float) -> tuple:
        """The estimate at the new angles ``y`` (rad), ``u_prev`` the voltages (V) applied
        over the period of ``h`` seconds before them."""
        c = self.config
        if self._actuator:
            u_prev = (actuator(u_prev[0], c.voltage_offset[0], c.dead_zone[0]),
                      actuator(u_prev[1], c.voltage_offset[1], c.dead_zone[1]))
        if self.config.source == 'observer':
            self.x = self.observer.update(y[0], y[1], u_prev, h)
            return self.x
        prev = self.x
        (a0, a1), (b0, b1) = (u.update(v, h) for u, v in zip(self.ureds, y))
        if self.started:
            self.rotor = self._rotor_step(self.rotor, u_prev, h)
            if self.rotor_gain[0] or self.rotor_gain[1]:
                self.rotor = self._rotor_correct(prev, (a1, b1), h)
        self.started = True
        self.x = (a0, a1, b0, b1) + self.rotor
        return self.x

    def _rotor_correct(self, prev, rates, h) -> tuple:
        """Move tau along the rate innovation (the model's one-step rate prediction from the
        previous estimate against the URED's new rate)."""
        p = self.config.params
        if self._derivs is None:
            self._derivs = make_output_derivatives(p, self.config.fidelity, True, partials=True)
        y1dd, y2dd, _, _, _, _, _, _, _, d1, _, d2 = self._derivs(prev)
        tau1, tau2, mr = self.rotor
        r1 = rates[0] - (prev[1] + h * y1dd)
        r2 = rates[1] - (prev[3] + h * y2dd)
        return (tau1 + self.rotor_gain[0] * r1 / (h * d1),
                tau2 + self.rotor_gain[1] * r2 / (h * d2), mr)

    def _rotor_step(self, r, u, h) -> tuple:
        """Exact discretisation of the rotor lags; M_R through its model."""
        p = self.config.params
        tau1, tau2, mr = r
        t1, t2 = rotor_lag_step(p, tau1, tau2, u[0], u[1], h)
        if self.config.fidelity == 'full':
            dtau1 = rotor_rates(p, tau1, tau2, u[0], u[1])[0]
            mr = mr + h * cross_reaction_rate(p, tau1, dtau1, mr)
        else:
            mr = static_cross_reaction(p, t1)
        return (t1, t2, mr)
