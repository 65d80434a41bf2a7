"""Failure injection on the rig path: the link's side of the faults, between the device and the
host, on the device's clock, so that a run with faults can be replayed.

A scenario's ``faults:`` block (a list; the kinds and their keys are
:mod:`trms_interface.faults`'s) goes to the device emulator (``--faults``), which runs either
device logic (the emulator's own or the reference firmware's C core) behind it. ``t0`` is
seconds of device time after the emulator's start. No ROS here: :class:`FaultInjector` is pure
logic (time and random generator given) for the link's bit errors, stalls and restarts;
:class:`~trms_interface.faults.FaultyPlant` the encoders' side around the emulated plant;
:class:`LinkAudit` the check that no corrupted command is ever applied; :class:`FaultSession`
all of it around one device.
"""
from __future__ import annotations

from collections import deque

import numpy as np

from trms_common.arith import clamp
from trms_interface.faults import FaultyPlant

from . import protocol as pr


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
