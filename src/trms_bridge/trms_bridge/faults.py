"""Failure injection on the rig path: faults put between the device and the host, and into the
device's encoders, on the device's clock, so that a run with faults can be replayed.

A scenario's ``faults:`` block (a list) goes to the device emulator (``--faults``), which runs
either device logic (the emulator's own or the reference firmware's C core) behind it:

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

``t0`` is seconds of device time after the emulator's start; a ``duration`` of 0 (bit errors,
stuck encoder) lasts to the end of the run. No ROS here: :class:`FaultInjector` is pure logic
(time and random generator given), :class:`FaultyPlant` the encoders' side of it around a
plant, :class:`LinkAudit` the check that no corrupted command is ever applied.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from trms_common.arith import clamp
from trms_common.config import ConfigError

from . import protocol as pr

KINDS = ('bit_errors', 'stall', 'reset', 'encoder_glitch', 'encoder_stuck')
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


class FaultInjector:
    """The link's side of the faults: :meth:`to_host` and :meth:`to_device` pass a direction's
    bytes at device time ``t`` (s), flipped or dropped as the active faults say;
    :meth:`reset_due` is true once per ``reset`` fault, at the first sample at or after its
    ``t0``. Counters: bits flipped and bytes dropped per direction, resets done."""

    def __init__(self, faults, rng: np.random.Generator):
        self.faults = tuple(faults)
        self.rng = rng
        self.reset()

    def reset(self) -> None:
        """No fault has acted yet."""
        self.flipped = {'to_host': 0, 'to_device': 0}
        self.dropped = {'to_host': 0, 'to_device': 0}
        self.resets_done = 0
        self._resets = sorted(f.t0 for f in self.faults if f.kind == 'reset')

    def _pass(self, t: float, data: bytes, direction: str) -> bytes:
        if not data:
            return data
        for f in self.faults:
            if f.kind == 'stall' and f.direction == direction and f.active(t):
                self.dropped[direction] += len(data)
                return b''
        ber = sum(f.ber for f in self.faults if f.kind == 'bit_errors' and f.active(t)
                  and f.direction in ('both', direction))
        if ber <= 0.0:
            return data
        bits = 8 * len(data)
        n = int(self.rng.binomial(bits, min(ber, 0.5)))
        if n == 0:
            return data
        out = bytearray(data)
        for b in self.rng.choice(bits, size=n, replace=False):
            out[b >> 3] ^= 1 << (b & 7)
        self.flipped[direction] += n
        return bytes(out)

    def to_host(self, t: float, data: bytes) -> bytes:
        """The device's bytes as the host receives them."""
        return self._pass(t, data, 'to_host')

    def to_device(self, t: float, data: bytes) -> bytes:
        """The host's bytes as the device receives them."""
        return self._pass(t, data, 'to_device')

    def reset_due(self, t: float) -> bool:
        """True once for each reset fault whose ``t0`` has come."""
        if self._resets and t >= self._resets[0]:
            self._resets.pop(0)
            self.resets_done += 1
            return True
        return False

    def counters(self) -> dict:
        """What the faults did to the link."""
        return {'bits_flipped_to_host': self.flipped['to_host'],
                'bits_flipped_to_device': self.flipped['to_device'],
                'bytes_dropped_to_host': self.dropped['to_host'],
                'bytes_dropped_to_device': self.dropped['to_device'],
                'resets': self.resets_done}


class FaultyPlant:
    """A plant as the device's encoders see it under the faults: a glitch adds its counts to
    one sample, a stuck encoder repeats the reading it had, and after a device restart the
    encoders count from where the beam was (:meth:`restart`). Time goes on for the plant
    across a restart (the beam does not restart). Everything else is the plant's."""

    def __init__(self, plant, faults, counts_per_turn: tuple, clock):
        self._plant = plant
        # (fault, its axis's index): the encoders' faults only
        self.faults = tuple((f, AXES.index(f.axis)) for f in faults
                            if f.kind in ('encoder_glitch', 'encoder_stuck'))
        self.rad_per_count = tuple(2.0 * math.pi / c for c in counts_per_turn)
        self.clock = clock              # the run's time (s), for the faults' t0
        self._forget()

    def _forget(self) -> None:
        self.zero, self.t_offset = (0.0, 0.0), 0.0
        self.held = [None, None]
        self.glitched = [False] * len(self.faults)
        self.glitches = 0

    def __getattr__(self, name):
        return getattr(self._plant, name)

    def reset(self) -> None:
        """Power-up of the whole rig: the plant from rest, no fault acted yet."""
        self._plant.reset()
        self._forget()

    def restart(self, elapsed_s: float) -> None:
        """The device restarted after ``elapsed_s`` of its clock: the encoders' zero is the
        beam's present position, and the plant's time carries on from there."""
        psi, phi = self._plant.measure()
        self.zero = (psi, phi)
        self.t_offset += elapsed_s

    def step(self, t, dt, u1, u2):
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


class LinkAudit:
    """The check that no command is applied that the host did not send: the host's frames as
    it sent them (before the link) and the device's SENSOR frames as it sent them say, sample
    by sample, which ACTUATOR frame the device applied and what it applied; an applied voltage
    that is neither 0 V nor that frame's (clamped to the device's limit) is counted in
    :attr:`corrupted_applied`. Also when the motors went to 0 V and back (``off_us``,
    ``on_us``: the run's time, us, of the SENSOR frames that first said so; ``clock()`` gives
    the run's time in s; the last 20 of each are kept), and for each 0 V how long after the
    last ACTUATOR frame that reached the device (``off_after_rx_us``: what the device's
    watchdog counts from; :meth:`device_got` sees the bytes after the link)."""

    def __init__(self, u_limit_mv: int, clock):
        self.limit = int(u_limit_mv)
        self.clock = clock
        self.host = pr.FrameDecoder()
        self.device = pr.FrameDecoder()
        self.sent = {}                  # seq -> (main mV, tail mV) enabled, as sent
        self.corrupted_applied = 0
        self.checked = 0
        self.off_us = deque(maxlen=20)
        self.on_us = deque(maxlen=20)
        self.delivered = pr.FrameDecoder()      # the host's frames as the device got them
        self.rx_us = None               # the run's time (us) of the last ACTUATOR frame it got
        self.off_after_rx_us = deque(maxlen=20)     # per 0 V: how long after that frame
        self._off = True

    def host_bytes(self, data: bytes) -> None:
        """What the host wrote, before the link."""
        for f in self.host.feed(data):
            if isinstance(f.body, pr.Actuator):
                b = f.body
                on = bool(b.flags & pr.ACT_ENABLE)
                self.sent[f.seq] = (clamp(b.main_mv, self.limit), clamp(b.tail_mv, self.limit)) \
                    if on else (0, 0)
                if len(self.sent) > 4096:
                    for k in list(self.sent)[:2048]:
                        del self.sent[k]

    def device_bytes(self, data: bytes) -> None:
        """What the device sent, before the link."""
        for f in self.device.feed(data):
            s = f.body
            if not isinstance(s, pr.Sensor):
                continue
            applied = (s.applied_main_mv, s.applied_tail_mv)
            off = applied == (0, 0)
            if off != self._off:
                now = int(round(self.clock() * 1e6))
                (self.off_us if off else self.on_us).append(now)
                if off:                 # one entry per 0 V, beside off_us's
                    self.off_after_rx_us.append(None if self.rx_us is None
                                                else now - self.rx_us)
            self._off = off
            if off:
                continue
            self.checked += 1
            if self.sent.get(s.last_actuator_seq) != applied:
                self.corrupted_applied += 1

    def device_got(self, data: bytes) -> None:
        """What of the host's bytes reached the device (after the link): the time of its last
        ACTUATOR frame, from which its watchdog counts."""
        for f in self.delivered.feed(data):
            if isinstance(f.body, pr.Actuator):
                self.rx_us = int(round(self.clock() * 1e6))

    def restart(self) -> None:
        """The device restarted: its stream starts afresh."""
        self.device.reset()

    def counters(self) -> dict:
        """The audit's findings."""
        return {'corrupted_applied': self.corrupted_applied, 'applied_checked': self.checked,
                'outputs_off_us': list(self.off_us), 'outputs_on_us': list(self.on_us),
                'outputs_off_after_rx_us': list(self.off_after_rx_us)}


class FaultSession:
    """The faults of one emulator run around its device: the device's plant wrapped in a
    :class:`FaultyPlant`, the link's bytes through a :class:`FaultInjector` and audited by a
    :class:`LinkAudit`. The emulator's loop calls :meth:`before_sample` before each sample,
    passes what the device sends through :meth:`outgoing` and what the host sent through
    :meth:`incoming`. Its time is the run's (s since the emulator started; a device restart
    does not restart it)."""

    def __init__(self, device, faults, rng: np.random.Generator):
        self.device = device
        cal = device.calibration
        self.plant = FaultyPlant(device.plant, faults, (cal.pitch.counts_per_turn,
                                                        cal.yaw.counts_per_turn), self.time)
        device.plant = self.plant
        self.injector = FaultInjector(faults, rng)
        self.audit = LinkAudit(int(round(device.u_limit * 1000)), self.time)

    def time(self) -> float:
        """Seconds since the run started."""
        return self.plant.t_offset + self.device.time_us * 1e-6

    def before_sample(self) -> None:
        """A reset fault due now restarts the device (the beam goes on)."""
        if self.injector.reset_due(self.time()):
            self.plant.restart(self.device.time_us * 1e-6)
            self.device.power_cycle()
            self.audit.restart()

    def outgoing(self, data: bytes) -> bytes:
        """The device's bytes, audited, then through the link."""
        self.audit.device_bytes(data)
        return self.injector.to_host(self.time(), data)

    def incoming(self, data: bytes) -> bytes:
        """The host's bytes, audited, then through the link, and what of them reaches the
        device seen by the audit too."""
        self.audit.host_bytes(data)
        out = self.injector.to_device(self.time(), data)
        self.audit.device_got(out)
        return out

    def counters(self) -> dict:
        """What the faults did and what the audit found."""
        return {**self.injector.counters(), **self.audit.counters(),
                'encoder_glitches': self.plant.glitches}
