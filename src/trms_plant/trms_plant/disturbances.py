"""Disturbance schedules on the seed's channels d2a, d3a (pitch) and d2b, d3b (yaw).

``d2a`` and ``d2b`` add to the angular accelerations psi'' and phi'' (rad/s^2): the unmatched
channels. ``d3a`` and ``d3b`` add to the rotor-state derivatives tau1' and tau2' (1/s): the
matched channels, which enter where the input does.

A disturbance is evaluated once per step at the step's start and held over the step (zero-order
hold), as a DAQ-driven rig would see it. Kinds:

- ``impulse``: ``amplitude`` is the area (channel unit x s), delivered within the one step that
  contains ``t0``: the discrete form of the seed's d(t - 5).
- ``step``: ``amplitude`` from ``t0`` on (until ``t1`` if given).
- ``pulse``: ``amplitude`` over [t0, t0 + width).
- ``sine``: ``amplitude * sin(2 pi frequency (t - t0) + phase)`` from ``t0`` (until ``t1``).
- ``gust``: band-limited Gaussian noise of standard deviation ``amplitude``: white noise through a
  first-order low-pass of cut-off ``frequency`` (Hz), drawn from the plant's generator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

import numpy as np

from trms_common.arith import anything, functions, select
from trms_common.config import ConfigError, as_float, check_keys

CHANNELS = ('d2a', 'd3a', 'd2b', 'd3b')
KINDS = ('impulse', 'step', 'pulse', 'sine', 'gust')


@dataclass(frozen=True)
class Disturbance:
    """One schedule on one channel (see the module docstring for the kinds)."""

    channel: str
    kind: str
    amplitude: float
    t0: float = 0.0
    t1: float = math.inf
    width: float = 0.0
    frequency: float = 0.0
    phase: float = 0.0

    @property
    def index(self) -> int:
        """The channel's index in d = (d2a, d3a, d2b, d3b)."""
        return CHANNELS.index(self.channel)


def parse_disturbances(items: Iterable[Mapping[str, Any]]) -> tuple:
    """Validate a list of mappings into :class:`Disturbance` objects."""
    if isinstance(items, Mapping) or isinstance(items, str):
        raise ConfigError('disturbances: expected a list of mappings')
    out = []
    for i, d in enumerate(items):
        where = f'disturbances[{i}]'
        if not isinstance(d, Mapping):
            raise ConfigError(f'{where}: expected a mapping')
        check_keys(d, ('channel', 'kind', 'amplitude', 't0', 't1', 'width', 'frequency',
                       'phase'), where)
        ch, kind = d.get('channel'), d.get('kind')
        if ch not in CHANNELS:
            raise ConfigError(f'{where}.channel: expected one of {", ".join(CHANNELS)}, '
                              f'got {ch!r}')
        if kind not in KINDS:
            raise ConfigError(f'{where}.kind: expected one of {", ".join(KINDS)}, got {kind!r}')
        if 'amplitude' not in d:
            raise ConfigError(f'{where}.amplitude: missing')
        t1 = d.get('t1')
        dist = Disturbance(
            channel=ch, kind=kind,
            amplitude=as_float(d['amplitude'], f'{where}.amplitude'),
            t0=as_float(d.get('t0', 0.0), f'{where}.t0', minimum=0.0),
            t1=math.inf if t1 is None else as_float(t1, f'{where}.t1', minimum=0.0),
            width=as_float(d.get('width', 0.0), f'{where}.width', minimum=0.0),
            frequency=as_float(d.get('frequency', 0.0), f'{where}.frequency', minimum=0.0),
            phase=as_float(d.get('phase', 0.0), f'{where}.phase'),
        )
        if kind == 'pulse' and dist.width <= 0.0:
            raise ConfigError(f'{where}.width: a pulse needs width > 0')
        if kind in ('sine', 'gust') and dist.frequency <= 0.0:
            raise ConfigError(f'{where}.frequency: a {kind} needs frequency > 0')
        if dist.t1 <= dist.t0:
            raise ConfigError(f'{where}.t1: must be after t0')
        out.append(dist)
    return tuple(out)


def _end(d: Disturbance):
    """When ``d`` stops acting (its t0 for an impulse, which acts in one step)."""
    if d.kind == 'impulse':
        return d.t0
    if d.kind == 'pulse':
        return np.minimum(d.t0 + d.width, d.t1)
    return d.t1


class DisturbanceSchedule:
    """Evaluates a tuple of disturbances, channel by channel, step by step.

    Holds the gust filters' states, so it has :meth:`reset`.
    """

    def __init__(self, disturbances: tuple):
        self.disturbances = tuple(disturbances)
        self._gust = [0.0] * len(self.disturbances)
        self._zero = (0.0, 0.0, 0.0, 0.0)
        # Outside [first start, last end] no disturbance acts and no gust filter runs: a
        # step there is all zeros (the plant asks every period; most lie outside).
        spans = [(np.min(d.t0), np.max(_end(d))) for d in self.disturbances]
        self._first = float(min((s for s, _ in spans), default=math.inf))
        self._last = float(max((e for _, e in spans), default=-math.inf))

    def reset(self) -> None:
        """The gusts' filter states to 0."""
        self._gust = [0.0] * len(self.disturbances)

    def evaluate(self, t: float, dt: float, rng) -> tuple:
        """Channel values (d2a, d3a, d2b, d3b) held over the step [t, t + dt).

        A batch's schedule has numpy arrays for amplitudes and instants (one element per
        run; :mod:`trms_engines.batch`): the same rules then give an array per channel."""
        # (one period of margin either side covers an impulse's step and the eps below)
        if t < self._first - dt or t > self._last + dt:
            return self._zero
        out = [0.0, 0.0, 0.0, 0.0]
        eps = 1e-9 * dt
        for i, d in enumerate(self.disturbances):
            if d.kind == 'impulse':
                hit = (t - eps <= d.t0) & (d.t0 < t + dt - eps)
                if anything(hit):
                    out[d.index] += select(hit, d.amplitude / dt, 0.0)
                continue
            active = (d.t0 - eps <= t) & (t < d.t1 - eps)
            if d.kind == 'gust':
                # First-order low-pass of white noise, stationary standard deviation amplitude.
                # The filter runs only while active, so the draws do not depend on t0.
                if active:
                    a = math.exp(-2.0 * math.pi * d.frequency * dt)
                    g = (a * self._gust[i]
                         + math.sqrt(1.0 - a * a) * d.amplitude * rng.standard_normal())
                    self._gust[i] = g
                    out[d.index] += g
                continue
            if not anything(active):
                continue
            if d.kind == 'step':
                value = d.amplitude
            elif d.kind == 'pulse':
                on = t < d.t0 + d.width - eps
                if not anything(on):
                    continue
                value = select(on, d.amplitude, 0.0)
            else:                           # sine
                sin = functions(d.t0).sin
                value = d.amplitude * sin(2.0 * math.pi * d.frequency * (t - d.t0) + d.phase)
            out[d.index] += select(active, value, 0.0)
        return tuple(out)
