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

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from trms_common.sources import check_source
from trms_common.config import ConfigError, as_float, check_keys, config_dir, load_yaml
from trms_plant.params import PlantParams, load_parameter_set

from trms_plant.linearization import make_output_derivatives

from .observer import NonlinearObserver
from .ured import Ured

NODE = '/trms/estimator'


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
    ured, obs = {}, {}
    for axis in ('pitch', 'yaw'):
        g = dict(merged.get('ured', {}).get(axis, {}))
        check_keys(g, ('k1', 'k2', 'mu', 'rotor_gain'), f'estimator.ured.{axis}')
        ured[axis] = {'k1': as_float(g.get('k1'), f'ured.{axis}.k1', minimum=0, strict_min=True),
                      'k2': as_float(g.get('k2'), f'ured.{axis}.k2', minimum=0, strict_min=True),
                      'mu': as_float(g.get('mu', 0.0), f'ured.{axis}.mu', minimum=0),
                      'rotor_gain': as_float(g.get('rotor_gain', 0.0), f'ured.{axis}.rotor_gain',
                                             minimum=0, maximum=1.0)}
        o = dict(merged.get('observer', {}).get(axis, {}))
        check_keys(o, ('lambda',), f'estimator.observer.{axis}')
        obs[axis] = {'lambda': as_float(o.get('lambda'), f'observer.{axis}.lambda', minimum=0,
                                        strict_min=True)}
    return EstimatorConfig(source=source, params=load_parameter_set(merged.get('parameter_set',
                                                                               'seed')),
                           fidelity=fidelity, ured=ured, observer=obs)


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
            self._derivs = make_output_derivatives(p, self.config.fidelity, True)
        y1dd, y2dd, *_ = self._derivs(prev)
        tau1, tau2, mr = self.rotor
        r1 = rates[0] - (prev[1] + h * y1dd)
        r2 = rates[1] - (prev[3] + h * y2dd)
        d1 = (2.0 * p.a1 * abs(prev[4]) + p.b1) / p.I1
        d2 = (2.0 * p.a2 * abs(prev[5]) + p.b2) / p.I2
        return (tau1 + self.rotor_gain[0] * r1 / (h * d1),
                tau2 + self.rotor_gain[1] * r2 / (h * d2), mr)

    def _rotor_step(self, r, u, h) -> tuple:
        """Exact discretisation of the rotor lags; M_R through its model."""
        p = self.config.params
        tau1, tau2, mr = r
        e1, e2 = math.exp(-h * p.T10 / p.T11), math.exp(-h * p.T20 / p.T21)
        t1 = e1 * tau1 + (1.0 - e1) * p.K1 / p.T10 * u[0]
        t2 = e2 * tau2 + (1.0 - e2) * p.K2 / p.T20 * u[1]
        if self.config.fidelity == 'full':
            dtau1 = (p.K1 * u[0] - p.T10 * tau1) / p.T11
            mr = mr + h * (p.Kc * (p.T0 * dtau1 + tau1) - mr) / p.Tp
        else:
            mr = 1.75 * p.Kc * (p.a1 * t1 * abs(t1) + p.b1 * t1)
        return (t1, t2, mr)
