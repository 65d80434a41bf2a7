"""Reference trajectories per axis, with analytic derivatives up to the third.

The controller of a relative-degree-3 output needs y_d, y_d', y_d'' and y_d'''. Every generator
here is a pure function of time (no state), so a graph run and an in-process run that sample the
same instants get the same numbers bit for bit.

Components (a list per axis, summed):

- ``hold``: ``value``.
- ``step``: ``amplitude`` at ``t0``, through the prefilter ``(w/(s + w))^4`` (``prefilter`` = w,
  rad/s): y_d then has continuous derivatives up to the third, and no overshoot. The 2 % settling
  time of the filtered step is about 9.1/w.
- ``square``: steps of +-``amplitude`` about ``offset`` every half ``period`` from ``t0``, each
  prefiltered as above.
- ``sine``: ``offset + amplitude sin(2 pi frequency (t - t0) + phase)`` for t >= t0 (frequency in
  Hz).
- ``multisine``: ``components: [[amplitude, omega (rad/s), phase], ...]`` (the paper's section
  4.4.1 writes its references this way).
- ``chirp``: linear sweep from ``f0`` to ``f1`` Hz over ``sweep`` seconds from ``t0``, then held
  at ``f1``.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from trms_common.config import ConfigError, as_float, check_keys

AXES = ('pitch', 'yaw')
KINDS = ('hold', 'step', 'square', 'sine', 'multisine', 'chirp')
_KEYS = {
    'hold': ('value',),
    'step': ('amplitude', 't0', 'prefilter'),
    'square': ('amplitude', 'offset', 'period', 't0', 'prefilter'),
    'sine': ('amplitude', 'frequency', 'phase', 'offset', 't0'),
    'multisine': ('components', 't0'),
    'chirp': ('amplitude', 'f0', 'f1', 'sweep', 't0'),
}
DEFAULT_PREFILTER = 3.0   # rad/s: 2 % settling of a step in about 3 s


def filtered_step(tau: float, w: float) -> tuple:
    """Unit step through (w/(s+w))^4, and its first three derivatives, at time ``tau`` after it."""
    if tau <= 0.0:
        return (0.0, 0.0, 0.0, 0.0)
    x = w * tau
    ex = math.exp(-x)
    x2 = x * x
    y = 1.0 - ex * (1.0 + x + x2 / 2.0 + x2 * x / 6.0)
    # The derivatives w^4 e^-x / 6 (tau^3, 3 tau^2 - w tau^3, 6 tau - 6 w tau^2 + w^2 tau^3)
    # in powers of x = w tau: products only, no pow (the reference is sampled every period).
    c = w * ex / 6.0
    return (y, c * x2 * x, w * c * x2 * (3.0 - x), w * w * c * x * (6.0 - 6.0 * x + x2))


class Component:
    """One term of an axis reference; ``sample(t)`` returns (y, y', y'', y''') (the kind's
    method, bound at construction)."""

    def __init__(self, spec: Mapping[str, Any], where: str):
        kind = spec.get('kind')
        if kind not in KINDS:
            raise ConfigError(f'{where}.kind: expected one of {", ".join(KINDS)}, got {kind!r}')
        check_keys(spec, ('kind',) + _KEYS[kind], where)
        self.kind = kind
        f = lambda k, d=None, **kw: as_float(spec.get(k, d), f'{where}.{k}', **kw)  # noqa: E731
        self.t0 = f('t0', 0.0, minimum=0.0) if kind != 'hold' else 0.0
        if kind == 'hold':
            self.value = f('value', 0.0)
        elif kind in ('step', 'square'):
            self.amplitude = f('amplitude')
            self.w = f('prefilter', DEFAULT_PREFILTER, minimum=0.0, strict_min=True)
            if kind == 'square':
                self.offset = f('offset', 0.0)
                self.half = 0.5 * f('period', minimum=0.0, strict_min=True)
                # Older transitions have settled to round-off (exp(-50) ~ 2e-22).
                self.window = int(math.ceil(50.0 / self.w / self.half)) + 1
        elif kind == 'sine':
            self.amplitude = f('amplitude')
            self.omega = 2.0 * math.pi * f('frequency', minimum=0.0, strict_min=True)
            self.phase = f('phase', 0.0)
            self.offset = f('offset', 0.0)
        elif kind == 'multisine':
            comps = spec.get('components')
            if not isinstance(comps, (list, tuple)) or not comps:
                raise ConfigError(f'{where}.components: expected [[amplitude, omega, phase], ...]')
            self.components = []
            for i, c in enumerate(comps):
                if not isinstance(c, (list, tuple)) or len(c) not in (2, 3):
                    raise ConfigError(f'{where}.components[{i}]: expected [amplitude, omega'
                                      ', phase]')
                vals = [as_float(v, f'{where}.components[{i}]') for v in c] + [0.0]
                self.components.append(tuple(vals[:3]))
        elif kind == 'chirp':
            self.amplitude = f('amplitude')
            self.f0 = f('f0', minimum=0.0)
            self.f1 = f('f1', minimum=0.0)
            self.sweep = f('sweep', minimum=0.0, strict_min=True)
        # The kind's method, bound once: the reference is sampled twice per period.
        self.sample = getattr(self, '_' + kind)

    def _hold(self, t: float) -> tuple:
        return (self.value, 0.0, 0.0, 0.0)

    def _step(self, t: float) -> tuple:
        a = self.amplitude
        y, d1, d2, d3 = filtered_step(t - self.t0, self.w)
        return (a * y, a * d1, a * d2, a * d3)

    def _sine(self, t: float) -> tuple:
        tau = t - self.t0
        if tau < 0.0:
            return (self.offset + self.amplitude * math.sin(self.phase), 0.0, 0.0, 0.0)
        return _sine(self.amplitude, self.omega, self.phase, tau, self.offset)

    def _multisine(self, t: float) -> tuple:
        tau = t - self.t0
        if tau < 0.0:
            return (sum(a * math.sin(p) for a, _, p in self.components), 0.0, 0.0, 0.0)
        out = [0.0, 0.0, 0.0, 0.0]
        for a, w, p in self.components:
            for i, v in enumerate(_sine(a, w, p, tau, 0.0)):
                out[i] += v
        return tuple(out)

    def _square(self, t: float) -> tuple:
        tau = t - self.t0
        if tau < 0.0:
            return (self.offset, 0.0, 0.0, 0.0)
        n = int(tau // self.half)                 # index of the latest transition
        level = lambda j: self.amplitude * (1.0 if j % 2 == 0 else -1.0) if j >= 0 else 0.0  # noqa
        first = max(0, n - self.window)
        out = [self.offset + level(first - 1), 0.0, 0.0, 0.0]
        for j in range(first, n + 1):
            jump = level(j) - level(j - 1)
            for i, v in enumerate(filtered_step(tau - j * self.half, self.w)):
                out[i] += jump * v
        return tuple(out)

    def _chirp(self, t: float) -> tuple:
        tau = t - self.t0
        if tau < 0.0:
            return (0.0, 0.0, 0.0, 0.0)
        a = self.amplitude
        rate = (self.f1 - self.f0) / self.sweep
        if tau <= self.sweep:
            th = 2.0 * math.pi * (self.f0 * tau + 0.5 * rate * tau * tau)
            th1 = 2.0 * math.pi * (self.f0 + rate * tau)
            th2 = 2.0 * math.pi * rate
        else:
            ts = self.sweep
            th = 2.0 * math.pi * (self.f0 * ts + 0.5 * rate * ts * ts + self.f1 * (tau - ts))
            th1 = 2.0 * math.pi * self.f1
            th2 = 0.0
        s, c = math.sin(th), math.cos(th)
        return (a * s, a * c * th1, a * (c * th2 - s * th1 * th1),
                a * (-c * th1 ** 3 - 3.0 * s * th1 * th2))


def _sine(a: float, w: float, p: float, tau: float, offset: float) -> tuple:
    s, c = math.sin(w * tau + p), math.cos(w * tau + p)
    return (offset + a * s, a * w * c, -a * w * w * s, -a * w ** 3 * c)


class AxisReference:
    """Sum of components for one axis."""

    def __init__(self, specs: Sequence[Mapping[str, Any]], where: str):
        if isinstance(specs, Mapping):
            specs = [specs]
        if not isinstance(specs, (list, tuple)):
            raise ConfigError(f'{where}: expected a list of components')
        self.components = [Component(s if isinstance(s, Mapping) else {}, f'{where}[{i}]')
                           for i, s in enumerate(specs)]
        if len(self.components) == 1:
            self.sample = self.components[0].sample

    def sample(self, t: float) -> tuple:
        """(y_d, y_d', y_d'', y_d''') of the axis at ``t`` (s): the sum of its components."""
        out = [0.0, 0.0, 0.0, 0.0]
        for c in self.components:
            for i, v in enumerate(c.sample(t)):
                out[i] += v
        return tuple(out)


class Reference:
    """Both axes. ``sample(t)`` -> ((psi_d, psi_d', psi_d'', psi_d'''), (phi_d, ...)).

    A missing axis holds 0. ``reset()`` exists for symmetry with the other cores (no state).
    """

    def __init__(self, spec: Mapping[str, Any] | None):
        spec = dict(spec or {})
        check_keys(spec, AXES, 'reference')
        self.axes = tuple(AxisReference(spec.get(a, [{'kind': 'hold', 'value': 0.0}]),
                                        f'reference.{a}') for a in AXES)
        self._pitch, self._yaw = (a.sample for a in self.axes)

    def reset(self) -> None:
        """Nothing to reset: a reference is a function of time."""

    def sample(self, t: float) -> tuple:
        """Both axes' (y_d, y_d', y_d'', y_d''') at ``t`` (s): rad, rad/s, rad/s^2, rad/s^3."""
        return (self._pitch(t), self._yaw(t))


def controller_reference(now: tuple, nxt: tuple, dt: float) -> tuple:
    """The controller's reference from two samples one period apart, as the topic carries it.

    ``now`` and ``nxt`` are per-axis (y, y', y'') at t and t + dt (extra items are ignored);
    the third derivative is their difference quotient. The node and the in-process engine both
    call this, so they compute the same y_d''' to the last bit.
    """
    (p0, y0), (p1, y1) = now, nxt          # pitch and yaw, now and one period later
    return ((p0[0], p0[1], p0[2], (p1[2] - p0[2]) / dt),
            (y0[0], y0[1], y0[2], (y1[2] - y0[2]) / dt))
