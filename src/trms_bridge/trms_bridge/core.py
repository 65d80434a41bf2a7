"""The bridge's logic between the serial link and the topics (no ROS, no serial port).

Per SENSOR frame k from the device, :meth:`BridgeCore.on_sensor` gives:

- the measurement of sample k (calibrated angles) and its stamp: the device's sample time on the
  host clock (:class:`ClockSync`);
- the voltages really applied over [t_{k-1}, t_k), as the device reports them in frame k, stamped
  t_{k-1} (the plant node's convention: an applied command carries the stamp of the sample that
  starts its period);
- the ACTUATOR frame for the period that starts at sample k, unless it went out already: the
  safety supervisor's output (the plant node's supervisor: clamp, NaN/Inf, watchdog, angle
  envelope, e-stop), converted for the wire by :func:`~trms_bridge.protocol.volts_to_mv`, which
  clamps again, so nothing unclamped is ever written.

The frame for the period after sample k goes out as soon as the command answering k has come
(:meth:`BridgeCore.reply`), so that the device has it before it takes sample k+1: one period
from sample to voltage, as in the simulated plant. Only when that command has not come by
sample k+1 does the frame wait for that sample (:meth:`BridgeCore.on_sensor`), carrying what
the supervisor allows then (the last command held, or 0 V once the watchdog has expired). One
ACTUATOR frame per SENSOR frame either way.

The supervisor runs on the host's monotonic clock (seconds), on which commands are stamped as
they arrive; so its watchdog zeroes the output at the first sample more than
``watchdog_timeout`` after the last valid command. A pause in the
samples longer than ``watchdog_timeout`` (the link stalled, the host held up) is not the
controller's silence: the supervisor waits for a fresh command instead (0 V until it comes,
no fault; :meth:`SafetySupervisor.rearm`), and the device's own watchdog has cut the rotors
meanwhile.
"""
from __future__ import annotations

from dataclasses import dataclass

from trms_interface.safety import SafetyConfig, SafetySupervisor

from . import protocol as pr
from .calibration import Calibration


def hello_mismatches(hello, rate_hz: int, calibration: Calibration) -> list:
    """What a device's HELLO says that differs from the bridge's own settings, as (level,
    line): its protocol (an error), rate and counts per turn (warnings: a firmware built for
    another encoder would otherwise give wrong angles without a word)."""
    out = []
    if hello.protocol != pr.VERSION:
        out.append(('error', f'device speaks protocol {hello.protocol}, the bridge '
                             f'{pr.VERSION}'))
    for what, device, bridge in (
            ('rate_hz', hello.rate_hz, rate_hz),
            ('pitch counts per turn', hello.pitch_counts_per_turn,
             calibration.pitch.counts_per_turn),
            ('yaw counts per turn', hello.yaw_counts_per_turn, calibration.yaw.counts_per_turn)):
        if device != bridge:
            out.append(('warning', f'the device says {what} {device}, the bridge is set to '
                                   f'{bridge}: the angles or the timing will be wrong unless '
                                   'one is changed'))
    return out


class ClockSync:
    """Device time (u32 microseconds, wrapping) -> host nanoseconds.

    The offset host - device is the smallest one seen (the frame with the least transport
    delay), raised by ``drift_ppm`` per elapsed device time so that a device clock running
    slow is followed; :meth:`reset` on reconnection (the device may have rebooted).
    """

    def __init__(self, drift_ppm: float = 200.0):
        self.drift = drift_ppm * 1e-6
        self.reset()

    def reset(self) -> None:
        """Forget the offset and the wraps (a new connection)."""
        self.offset_ns = None
        self.last_us = None
        self.wraps = 0
        self.last_dev_ns = 0                # the last frame's device time (ns since its start)

    def went_back(self, device_time_us: int) -> bool:
        """Whether the device's clock went back since the last frame (by less than half
        its range: not a wrap of the u32, a device that restarted)."""
        last = self.last_us
        return last is not None and device_time_us < last and last - device_time_us <= 1 << 31

    def device_ns(self, device_time_us: int) -> int:
        """The device's microsecond clock (a u32 that wraps) as ns since its start, wraps
        counted."""
        if self.last_us is not None and device_time_us < self.last_us \
                and not self.went_back(device_time_us):
            self.wraps += 1
        self.last_us = device_time_us
        return ((self.wraps << 32) + device_time_us) * 1000

    def host_ns(self, device_time_us: int, rx_ns: int) -> int:
        """A device instant on the host's clock (ns): the smallest host-minus-device offset
        seen, let grow by the drift bound since (the frame with the least transport delay)."""
        dev = self.device_ns(device_time_us)
        seen = rx_ns - dev
        if self.offset_ns is None:
            self.offset_ns = seen
        else:
            leak = int((dev - self.last_dev_ns) * self.drift)
            self.offset_ns = min(self.offset_ns + leak, seen)
        self.last_dev_ns = dev
        return dev + self.offset_ns


@dataclass
class Sample:
    """One sample for the topics: its host stamp, the calibrated angles, the voltages the device
    applied over the period before, and an actuator frame to send now."""
    stamp_ns: int                       # sample k on the host clock
    angles: tuple                       # (psi, phi), rad
    applied: tuple | None               # (stamp_ns of sample k-1, u1, u2), V; None at first
    actuator: bytes | None              # frame to send now (None: sent on the command)


class BridgeCore:
    """The bridge's logic between the link's frames and the topics (no ROS, no port): sensor
    frames to samples (calibration, clock, safety), commands to actuator frames, the link's
    health."""
    def __init__(self, calibration: Calibration, safety: SafetyConfig):
        self.calibration = calibration
        self.safety = SafetySupervisor(safety)
        self.clock = ClockSync()
        self.restarts = 0                   # device restarts seen (a latched fault each)
        self.running_seen = False           # a frame without the device's BOOT flag seen
        self.rehome = False                 # the encoders' zero is lost: zero them again
        self.reset()

    def reset(self) -> None:
        """Forget the link (a new connection): clock, sequence numbers, last sample."""
        self.safety.reset()
        self.link_reset()

    def link_reset(self) -> None:
        """A new connection: the clock sync, the host's sequence number and what the last
        connection's samples left (angles, status, counters) forgotten."""
        self.clock.reset()
        self.seq = 0
        self.prev_stamp = None
        self.angles = (0.0, 0.0)
        self.status = 0
        self.clear_pending = False
        self.samples = 0
        self.late_commands = 0
        self.answered_ns = -1
        self.replied_ns = -1                # the sample whose command went out at once
        self.device_faults = 0
        self.rx_t = None                    # host time of the last SENSOR frame taken
        self.sample_gaps = 0                # pauses longer than the watchdog timeout

    # -- host side inputs ----------------------------------------------------------------------
    def command(self, t: float, stamp_ns: int, u1: float, u2: float) -> bool:
        """A command received at host time ``t`` (s), answering the sample ``stamp_ns``."""
        self.answered_ns = max(self.answered_ns, stamp_ns)
        return self.safety.command(t, u1, u2)

    def reply(self, t: float, stamp_ns: int) -> bytes | None:
        """After :meth:`command` (at host time ``t``, answering sample ``stamp_ns``): the
        ACTUATOR frame for the period after that sample, if it is the latest sample and its
        period has none yet; else None (the next sample's frame carries the command)."""
        if stamp_ns != self.prev_stamp or self.replied_ns == stamp_ns:
            return None
        self.replied_ns = stamp_ns
        return self.period_frame(t)

    def estop(self) -> None:
        """Latch the e-stop: 0 V until the faults are reset."""
        self.safety.estop()

    def reset_faults(self, t: float) -> tuple:
        """Clear the latched faults if the angles are inside the envelope: (success, message)."""
        ok, text = self.safety.reset_faults(self.angles[0], self.angles[1], t)
        if ok:
            self.clear_pending = True       # and ask the device to clear its own
        return ok, text

    # -- device side ---------------------------------------------------------------------------
    def period_frame(self, t: float, active: bool = True) -> bytes:
        """The ACTUATOR frame of what the supervisor allows at host time ``t`` (0 V and no
        ENABLE while not ``active``)."""
        u = self.safety.output(t, *self.angles) if active else (0.0, 0.0)
        return self.actuator_frame(u, enable=active and not self.safety.faulted)

    def actuator_frame(self, u: tuple, enable: bool) -> bytes:
        """The ACTUATOR frame (bytes to send) for the voltages ``u`` (V, clamped to u_max, in
        mV), enabled or not; a pending clear of the device's faults goes with it."""
        um = self.safety.config.u_max
        flags = (pr.ACT_ENABLE if enable else 0) | (pr.ACT_CLEAR if self.clear_pending else 0)
        self.clear_pending = False
        return self.frame(pr.Actuator(pr.volts_to_mv(u[0], um), pr.volts_to_mv(u[1], um),
                                      flags))

    def frame(self, body) -> bytes:
        """``body`` encoded with the host's next sequence number (one counter for every frame
        the host sends, as the protocol says)."""
        out = pr.encode(body, self.seq)
        self.seq = (self.seq + 1) & 0xFFFF
        return out

    def device_restarted(self, why: str) -> None:
        """The device restarted under a running bridge: its encoders count from wherever the
        beam was when it did, so the calibration's zero is stale. 0 V and a latched ``device``
        fault; :attr:`rehome` asks for the encoders to be zeroed again (at rest); the clock
        sync starts afresh (the device's clock restarted)."""
        self.restarts += 1
        self.safety.device_fault(f'the device restarted ({why}): its encoders lost their '
                                 'zero; the bridge zeroes them again at rest, then '
                                 '/trms/reset_faults')
        self.clock.reset()
        self.rehome = True
        self.running_seen = False           # the new device's first second: its BOOT flag

    def _restart_seen(self, s: pr.Sensor) -> str:
        """Why frame ``s`` says the device restarted ('' if it does not): its clock went back
        (not a wrap), or its BOOT flag came back after frames without it."""
        if self.clock.went_back(s.device_time_us):
            return f'its clock went back from {self.clock.last_us} to {s.device_time_us} us'
        if s.status & pr.ST_BOOT:
            if self.running_seen:
                return 'its BOOT flag is set again'
        else:
            self.running_seen = True
        return ''

    def on_sensor(self, s: pr.Sensor, t: float, rx_ns: int, active: bool = True) -> Sample:
        """Frame ``s`` received at host time ``t`` (monotonic s) and ``rx_ns`` (ROS clock).
        ``active`` False (graph not connected yet): outputs stay off. The sample's
        ``actuator`` is None when :meth:`reply` has sent this period's frame already. Each
        sample goes through the supervisor's plausibility check at its own instant; a device
        that restarted (:meth:`device_restarted`) is a latched fault."""
        why = self._restart_seen(s)
        if why:
            self.device_restarted(why)
        if self.rx_t is not None and t - self.rx_t > self.safety.config.watchdog_timeout:
            # no sample for longer than the watchdog: the link stalled or the host was held
            # up; the controller had nothing to answer, so its silence is no fault, but it
            # must answer afresh before the rig is driven (the device's own watchdog has
            # cut the rotors meanwhile)
            self.sample_gaps += 1
            self.safety.rearm()
        self.rx_t = t
        stamp = self.clock.host_ns(s.device_time_us, rx_ns)
        self.angles = self.calibration.angles(s.pitch_counts, s.yaw_counts)
        # the plausibility check on the device's own clock: the host stamps move when the
        # clock sync finds a quicker frame (by up to a period and more at once), and a step of
        # a count over a period shortened to microseconds would read as a glitch
        self.safety.sample(self.clock.last_dev_ns * 1e-9, *self.angles)
        if s.status & pr.ST_OUTPUTS_OFF and not self.status & pr.ST_OUTPUTS_OFF:
            self.device_faults += 1
        self.status = s.status
        applied = None
        if self.prev_stamp is not None:
            applied = (self.prev_stamp, s.applied_main_mv * 1e-3, s.applied_tail_mv * 1e-3)
            if active and self.answered_ns < self.prev_stamp \
                    and self.safety.last_valid_time is not None:
                self.late_commands += 1
        if active and self.prev_stamp is not None and self.replied_ns == self.prev_stamp:
            frame = None                    # sent when the command came
        else:
            frame = self.period_frame(t, active)
        self.prev_stamp = stamp
        self.samples += 1
        return Sample(stamp, self.angles, applied, frame)

    def device_flags(self) -> str:
        """The device's status flags of the last sensor frame, as words."""
        names = [n for bit, n in pr.STATUS_NAMES.items() if self.status & bit]
        return ', '.join(names) if names else 'none'
