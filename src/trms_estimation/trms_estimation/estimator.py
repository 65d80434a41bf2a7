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

from dataclasses import dataclass, field, replace
from typing import Any, Mapping

from trms_common.sources import check_source
from trms_common.config import ConfigError, as_float, check_keys, config_dir, load_yaml
from trms_common.parameters import Param
from trms_plant.params import PlantParams, load_parameter_set

from trms_plant.linearization import make_output_derivatives
from trms_plant.model import (cross_reaction_rate, rotor_lag_step, rotor_rates,
                              static_cross_reaction)

from .observer import NonlinearObserver
from .ured import Ured

NODE = '/trms/estimator'
AXES = ('pitch', 'yaw')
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


def gain_param(group: str, axis: str, gain: str, value) -> Param:
    """The declaration of one estimator gain, live, with ``value`` as its default (checked:
    ConfigError naming ``group.axis.gain``)."""
    text, unit, low, high, above, _ = GAINS[group][gain]
    name = f'{group}.{axis}.{gain}'
    return Param(name, as_float(value, name), f'{text}, {axis}', unit, low=low, high=high,
                 above=above, live=True)


@dataclass
class EstimatorConfig:
    source: str
    params: PlantParams
    fidelity: str = 'seed'
    ured: dict = field(default_factory=dict)       # axis -> {k1, k2, mu, rotor_gain}
    observer: dict = field(default_factory=dict)   # axis -> {lambda}


def load_estimation_yaml(path=None) -> dict:
    """The ``ros__parameters`` of ``config/estimation.yaml`` (the estimator node's file)."""
    p = path or config_dir('trms_estimation') / 'estimation.yaml'
    data = load_yaml(p)
    try:
        return dict(data[NODE]['ros__parameters'])
    except (TypeError, KeyError):
        raise ConfigError(f'{p}: expected "{NODE}: ros__parameters:" at the top') from None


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
    check_keys(merged, ('source', 'parameter_set', 'model_fidelity', 'ured', 'observer',
                        'rate_hz', 'use_sim_time'), 'estimator')
    source = check_source(merged.get('source', 'observer'), 'estimator.source')
    fidelity = merged.get('model_fidelity', 'seed')
    if fidelity not in ('seed', 'full'):
        raise ConfigError(f'estimator.model_fidelity: expected seed or full, got {fidelity!r}')
    gains = {}
    for group, table in GAINS.items():
        gains[group] = {}
        for axis in AXES:
            given = dict(merged.get(group, {}).get(axis, {}))
            check_keys(given, table, f'estimator.{group}.{axis}')
            gains[group][axis] = {
                g: gain_param(group, axis, g, given.get(g, spec_[-1])).default
                for g, spec_ in table.items()}
    return EstimatorConfig(source=source, params=load_parameter_set(merged.get('parameter_set',
                                                                               'seed')),
                           fidelity=fidelity, ured=gains['ured'], observer=gains['observer'])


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
        self.observer.reset()
        for u in self.ureds:
            u.reset()
        self.rotor = (0.0, 0.0, 0.0)       # tau1, tau2, M_R of the open-loop rotor model
        self.x = (0.0,) * 7
        self.started = False

    def update(self, y, u_prev, h: float) -> tuple:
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
