"""Open-loop voltage profiles: what an open-loop scenario applies to the rotors.

An identification experiment excites the plant with voltages, not with a reference: steps
and staircases for the static thrust curves, multisines, PRBS and chirps for the dynamics.
Every signal here is a pure function of time (its random parts drawn once, at construction,
from its own seed), so a graph run and an in-process run apply the same volts bit for bit.

A scenario's ``open_loop`` is either the breakpoint list ``[[t, u1, u2], ...]`` (held until
the next row) or a mapping::

    open_loop:
      main: [{kind: steps, t0: 2, dwell: 4, levels: [0.5, 1.0, 1.5]}, ...]   # u1, summed
      tail: [{kind: multisine, t0: 2, t1: 40, amplitude: 1.0, f_min: 0.05, f_max: 1.5}]
      guard: {yaw: {kp: 1.5, kd: 1.0, limit: 1.2}}

Components (each on from ``t0`` until ``t1``, when given; 0 outside):

- ``hold``: ``value``.
- ``steps``: ``levels`` in turn, each held ``dwell`` seconds.
- ``multisine``: ``components`` sines at log-spaced frequencies in [f_min, f_max] Hz with
  Schroeder's phases (a low crest factor), scaled so that the sum's peak is ``amplitude``.
- ``prbs``: +-``amplitude`` about ``offset``, a new random sign every ``bit`` seconds
  (``seed``).
- ``chirp``: ``amplitude`` sin of a linear sweep from ``f0`` to ``f1`` Hz over [t0, t1].

``guard`` adds a hold of the yaw on the *measured* angle, ``-kp (phi - phi_0) - kd phi'``
clamped to +-``limit`` V, with phi_0 the first measured yaw and phi' its rate (the measured
angle's difference quotient through a first-order filter of ``RATE_FILTER_S``): yaw has no
restoring force, and a small hold keeps a long tail-rotor experiment away from the stops.
The voltage applied is what identification reads (the applied command), so the hold does not
bias the fit.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from trms_common.config import ConfigError, as_float, check_keys

ROTORS = ('main', 'tail')
RATE_FILTER_S = 0.05            # the guard's yaw rate: a first-order filter of this constant
KINDS = ('hold', 'steps', 'multisine', 'prbs', 'chirp')
_KEYS = {
    'hold': ('value',),
    'steps': ('levels', 'dwell'),
    'multisine': ('amplitude', 'f_min', 'f_max', 'components'),
    'prbs': ('amplitude', 'offset', 'bit', 'seed'),
    'chirp': ('amplitude', 'f0', 'f1'),
}


class Signal:
    """One component of a rotor's voltage; ``value(t)`` in volts."""

    def __init__(self, spec: Mapping[str, Any], where: str):
        if not isinstance(spec, Mapping):
            raise ConfigError(f'{where}: expected a mapping with a kind')
        kind = spec.get('kind')
        if kind not in KINDS:
            raise ConfigError(f'{where}.kind: expected one of {", ".join(KINDS)}, got {kind!r}')
        check_keys(spec, ('kind', 't0', 't1') + _KEYS[kind], where)
        f = lambda k, d=None, **kw: as_float(spec.get(k, d), f'{where}.{k}', **kw)  # noqa: E731
        self.kind = kind
        self.t0 = f('t0', 0.0, minimum=0.0)
        self.t1 = (f('t1', minimum=self.t0, strict_min=True) if 't1' in spec else math.inf)
        if kind == 'hold':
            self.level = f('value')
        elif kind == 'steps':
            levels = spec.get('levels')
            if not isinstance(levels, (list, tuple)) or not levels:
                raise ConfigError(f'{where}.levels: expected a list of voltages')
            self.levels = [as_float(v, f'{where}.levels[{i}]') for i, v in enumerate(levels)]
            self.dwell = f('dwell', minimum=0.0, strict_min=True)
            self.t1 = min(self.t1, self.t0 + self.dwell * len(self.levels))
        elif kind == 'multisine':
            n = spec.get('components', 8)
            if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 64:
                raise ConfigError(f'{where}.components: expected an integer in [1, 64]')
            lo = f('f_min', minimum=0.0, strict_min=True)
            hi = f('f_max', minimum=lo)
            self.omega = 2.0 * math.pi * np.geomspace(lo, hi, n)
            k = np.arange(1, n + 1)
            self.phase = -math.pi * k * (k - 1) / n          # Schroeder's phases
            # the peak over the signal's first 200 s (or its window), sampled at 1 kHz
            span = min(self.t1 - self.t0, 200.0)
            tt = np.arange(0.0, span, 1e-3)[:, None]
            peak = float(np.max(np.abs(np.sin(self.omega * tt + self.phase).sum(axis=1))))
            self.scale = f('amplitude') / peak
        elif kind == 'prbs':
            self.amplitude = f('amplitude')
            self.offset = f('offset', 0.0)
            self.bit = f('bit', minimum=0.0, strict_min=True)
            seed = spec.get('seed', 0)
            if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                raise ConfigError(f'{where}.seed: expected an integer >= 0')
            span = self.t1 - self.t0 if math.isfinite(self.t1) else 600.0
            bits = int(math.ceil(span / self.bit)) + 1
            self.signs = np.random.default_rng(seed).choice((-1.0, 1.0), size=bits).tolist()
        elif kind == 'chirp':
            if not math.isfinite(self.t1):
                raise ConfigError(f'{where}.t1: a chirp needs its end')
            self.amplitude = f('amplitude')
            self.f0 = f('f0', minimum=0.0)
            self.f1 = f('f1', minimum=0.0)

    def value(self, t: float) -> float:
        """The component's voltage at ``t`` (s)."""
        if t < self.t0 or t >= self.t1:
            return 0.0
        tau = t - self.t0
        kind = self.kind
        if kind == 'hold':
            return self.level
        if kind == 'steps':
            return self.levels[min(int(tau // self.dwell), len(self.levels) - 1)]
        if kind == 'multisine':
            return self.scale * sum(math.sin(w * tau + p)
                                    for w, p in zip(self.omega.tolist(), self.phase.tolist()))
        if kind == 'prbs':
            return self.offset + self.amplitude * self.signs[min(int(tau // self.bit),
                                                                 len(self.signs) - 1)]
        rate = (self.f1 - self.f0) / (self.t1 - self.t0)
        return self.amplitude * math.sin(2.0 * math.pi * (self.f0 * tau + 0.5 * rate * tau * tau))


class Excitation:
    """Both rotors' voltages: ``voltage(t, y)`` -> (u1, u2) in volts, ``y`` the measured
    (pitch, yaw) of the same sample (read by the yaw guard only). ``reset()`` forgets the
    guard's starting angle."""

    def __init__(self, spec: Mapping[str, Any] | Sequence, where: str = 'open_loop'):
        self.rows: list = []
        self.signals: tuple = ((), ())
        self.guard = None
        if isinstance(spec, Mapping):
            check_keys(spec, ROTORS + ('guard',), where)
            self.signals = tuple(_signals(spec.get(r) or [], f'{where}.{r}') for r in ROTORS)
            guard = spec.get('guard')
            if guard:
                check_keys(guard, ('yaw',), f'{where}.guard')
                g = guard['yaw'] or {}
                check_keys(g, ('kp', 'kd', 'limit'), f'{where}.guard.yaw')
                self.guard = tuple(as_float(g.get(k, d), f'{where}.guard.yaw.{k}', minimum=0.0)
                                   for k, d in (('kp', 0.5), ('kd', 0.0), ('limit', 0.5)))
        else:
            for i, row in enumerate(spec or []):
                if not isinstance(row, (list, tuple)) or len(row) != 3:
                    raise ConfigError(f'{where}[{i}]: expected [t, u1, u2]')
                self.rows.append(tuple(as_float(v, f'{where}[{i}]') for v in row))
            if any(b[0] < a[0] for a, b in zip(self.rows, self.rows[1:])):
                raise ConfigError(f'{where}: times must not decrease')
        self.reset()

    def __bool__(self) -> bool:
        return bool(self.rows or self.signals[0] or self.signals[1])

    def reset(self) -> None:
        """The guard's reference and rate filter back to their start."""
        self._yaw0 = None
        self._last = None           # (t, yaw) of the previous sample
        self._rate = 0.0            # the measured yaw's rate, filtered (RATE_FILTER_S)

    def end(self) -> float:
        """When the last component ends (s): the shortest run that applies all of it."""
        ends = [s.t1 for sig in self.signals for s in sig] + [r[0] for r in self.rows]
        return max((e for e in ends if math.isfinite(e)), default=0.0)

    def voltage(self, t: float, y: Sequence[float] | None = None) -> tuple:
        """The voltages (u1, u2) at ``t`` (s) for the measured angles ``y`` (rad)."""
        if self.rows:
            u = (0.0, 0.0)
            for t0, u1, u2 in self.rows:
                if t + 1e-12 >= t0:
                    u = (u1, u2)
                else:
                    break
            return u
        main, tail = self.signals
        u1 = sum(s.value(t) for s in main)
        u2 = sum(s.value(t) for s in tail)
        if self.guard is not None and y is not None:
            if self._yaw0 is None:
                self._yaw0 = y[1]
            kp, kd, limit = self.guard
            if kd > 0.0 and self._last is not None and t > self._last[0]:
                h = t - self._last[0]
                raw = (y[1] - self._last[1]) / h
                self._rate += h / (RATE_FILTER_S + h) * (raw - self._rate)
            self._last = (t, y[1])
            hold = -kp * (y[1] - self._yaw0) - kd * self._rate
            u2 += limit if hold > limit else -limit if hold < -limit else hold
        return (u1, u2)


def _signals(specs, where: str) -> tuple:
    if isinstance(specs, Mapping):
        specs = [specs]
    if not isinstance(specs, (list, tuple)):
        raise ConfigError(f'{where}: expected a list of components')
    return tuple(Signal(s, f'{where}[{i}]') for i, s in enumerate(specs))
