"""Faults on purpose: their description (a scenario's ``faults:`` list) and the encoders' side
of them around a plant, which both sources of samples share: the device emulator behind the
bridge (``trms_bridge.faults`` adds the link's side: bit errors, stalls, restarts) and the
plant simulator node, and the in-process engine, where the encoders' faults apply alone.

The kinds (``t0`` in s of the source's time from its start; a ``duration`` of 0 lasts to the
end of the run):

- ``{kind: bit_errors, ber: 1e-4, t0: 1.0, duration: 2.0, direction: both}``: every bit on the
  link flips with probability ``ber`` (``direction``: ``to_host``, ``to_device`` or ``both``);
- ``{kind: stall, t0: 2.0, duration: 0.06, direction: to_device}``: the link carries nothing in
  that direction for ``duration`` s (``to_host``: the device's frames are lost; ``to_device``:
  the host's);
- ``{kind: reset, t0: 2.0}``: the device restarts (a new HELLO, its clock from 0, the
  encoders counting from wherever the beam is: the zero is lost);
- ``{kind: encoder_glitch, t0: 2.0, axis: pitch, counts: 300}``: one sample reads
  ``counts`` more than the encoder's position;
- ``{kind: encoder_stuck, t0: 2.0, duration: 1.0, axis: yaw}``: the encoder reads the same
  count for ``duration`` s.

The first three need a link and a device (the emulated rig); the encoders' two apply to any
plant. Pure: no ROS, no clock of its own (the caller's is given).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from trms_common.config import ConfigError

ENCODER_KINDS = ('encoder_glitch', 'encoder_stuck')     # any plant's
LINK_KINDS = ('bit_errors', 'stall', 'reset')             # a link and a device's
KINDS = LINK_KINDS + ENCODER_KINDS
DIRECTIONS = {'bit_errors': ('both', 'to_host', 'to_device'), 'stall': ('to_host', 'to_device')}
AXES = ('pitch', 'yaw')
_KEYS = {'bit_errors': {'ber', 'duration', 'direction'}, 'stall': {'duration', 'direction'},
         'reset': set(), 'encoder_glitch': {'axis', 'counts'},
         'encoder_stuck': {'axis', 'duration'}}


@dataclass(frozen=True)
class Fault:
    """One fault: its kind, start ``t0`` (s of device time) and what it needs (see the module
    text). ``duration`` 0 lasts to the end (bit errors, a stuck encoder)."""

    kind: str
    t0: float
    duration: float = 0.0
    direction: str = 'both'
    ber: float = 0.0
    axis: str = 'pitch'
    counts: int = 300

    def active(self, t: float) -> bool:
        """Whether the fault acts at device time ``t`` (s)."""
        if t < self.t0:
            return False
        return self.duration <= 0.0 or t < self.t0 + self.duration


def parse_faults(data, where: str = 'faults') -> tuple:
    """A scenario's ``faults:`` list as :class:`Fault` records; ConfigError naming the entry
    and the key that is wrong."""
    if data is None:
        return ()
    if not isinstance(data, (list, tuple)):
        raise ConfigError(f'{where}: expected a list of faults, got {type(data).__name__}')
    out = []
    for i, f in enumerate(data):
        at = f'{where}[{i}]'
        if not isinstance(f, dict):
            raise ConfigError(f'{at}: expected a mapping with a kind')
        kind = f.get('kind')
        if kind not in KINDS:
            raise ConfigError(f'{at}.kind: expected one of {", ".join(KINDS)}, got {kind!r}')
        extra = set(f) - {'kind', 't0'} - _KEYS[kind]
        if extra:
            raise ConfigError(f'{at}: {kind} takes no {", ".join(sorted(extra))} (it takes '
                              f't0{"".join(", " + k for k in sorted(_KEYS[kind]))})')
        if 't0' not in f:
            raise ConfigError(f'{at}.t0: the start (s of device time) is required')
        t0 = _number(f['t0'], f'{at}.t0', 0.0)
        duration = _number(f.get('duration', 0.0), f'{at}.duration', 0.0)
        if kind == 'stall' and duration <= 0.0:
            raise ConfigError(f'{at}.duration: a stall needs a duration > 0 (s)')
        direction = f.get('direction', DIRECTIONS.get(kind, ('both',))[0])
        if kind in DIRECTIONS and direction not in DIRECTIONS[kind]:
            raise ConfigError(f'{at}.direction: expected one of '
                              f'{", ".join(DIRECTIONS[kind])}, got {direction!r}')
        ber = _number(f.get('ber', 0.0), f'{at}.ber', 0.0)
        if kind == 'bit_errors' and not 0.0 < ber <= 0.5:
            raise ConfigError(f'{at}.ber: a bit error rate in (0, 0.5], got {ber!r}')
        axis = f.get('axis', 'pitch')
        if axis not in AXES:
            raise ConfigError(f'{at}.axis: expected pitch or yaw, got {axis!r}')
        counts = f.get('counts', 300)
        if not isinstance(counts, int) or isinstance(counts, bool):
            raise ConfigError(f'{at}.counts: expected a whole number of counts, got {counts!r}')
        out.append(Fault(kind, t0, duration, direction, ber, axis, counts))
    return tuple(out)


def _number(v, what: str, minimum: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or v < minimum:
        raise ConfigError(f'{what}: expected a number >= {minimum:g}, got {v!r}')
    return float(v)


class FaultyPlant:
    """A plant as the device's encoders see it under the faults: a glitch adds its counts to
    one sample, a stuck encoder repeats the reading it had, and after a device restart the
    encoders count from where the beam was (:meth:`restart`). Time goes on for the plant
    across a restart (the beam does not restart). Everything else is the plant's."""

    def __init__(self, plant, faults, counts_per_turn: tuple, clock=None):
        self._plant = plant
        # (fault, its axis's index): the encoders' faults only
        self.faults = tuple((f, AXES.index(f.axis)) for f in faults
                            if f.kind in ENCODER_KINDS)
        self.rad_per_count = tuple(2.0 * math.pi / c for c in counts_per_turn)
        # the faults' time (s): the caller's clock, or the end of the last step (the instant
        # the next measurement is of)
        self.clock = clock or self.stepped_to
        self._forget()

    def _forget(self) -> None:
        self.zero, self.t_offset, self._t = (0.0, 0.0), 0.0, 0.0
        self.held = [None, None]
        self.glitched = [False] * len(self.faults)
        self.glitches = 0

    def stepped_to(self) -> float:
        """The time the plant was stepped to (s; 0 after a reset)."""
        return self._t

    def __getattr__(self, name):
        return getattr(self._plant, name)

    def reset(self, *args, **kwargs):
        """Power-up of the whole rig: the plant from rest (the plant's ``reset``, its
        arguments), no fault acted yet."""
        out = self._plant.reset(*args, **kwargs)
        self._forget()
        return out

    def restart(self, elapsed_s: float) -> None:
        """The device restarted after ``elapsed_s`` of its clock: the encoders' zero is the
        beam's present position, and the plant's time carries on from there."""
        psi, phi = self._plant.measure()
        self.zero = (psi, phi)
        self.t_offset += elapsed_s

    def step(self, t, dt, u1, u2):
        """The plant's step over [t, t + dt] (s) under the voltages (V), on the plant's time."""
        self._t = t + dt
        return self._plant.step(t + self.t_offset, dt, u1, u2)

    def measure(self) -> tuple:
        """The angles the encoders read (rad, relative to their zero)."""
        psi, phi = self._plant.measure()
        y = [psi - self.zero[0], phi - self.zero[1]]
        t = self.clock()
        for i, (f, a) in enumerate(self.faults):
            if f.kind == 'encoder_glitch' and t >= f.t0 and not self.glitched[i]:
                self.glitched[i] = True
                self.glitches += 1
                y[a] += f.counts * self.rad_per_count[a]
            elif f.kind == 'encoder_stuck':
                if f.active(t):
                    if self.held[a] is None:
                        self.held[a] = y[a]
                    y[a] = self.held[a]
                else:
                    self.held[a] = None
        return y[0], y[1]


def with_encoder_faults(plant, faults, counts_per_turn: int):
    """``plant`` as its encoders read it under the encoders' faults of ``faults`` (a
    :class:`FaultyPlant` on the time the plant is stepped to; a glitch's counts are of
    ``counts_per_turn``, positive: the plant's as a device counts them,
    ``trms_plant.params.SensorConfig.device_counts``), or ``plant`` itself if ``faults``
    holds none."""
    if not any(f.kind in ENCODER_KINDS for f in faults):
        return plant
    if counts_per_turn <= 0:
        raise ValueError(f'counts_per_turn: expected a positive count, got {counts_per_turn}')
    return FaultyPlant(plant, faults, (counts_per_turn, counts_per_turn))
