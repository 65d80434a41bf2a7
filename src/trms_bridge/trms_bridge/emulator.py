"""Device emulator: the plant model behind a pseudo-terminal, speaking the bridge protocol.

It plays the rig's microcontroller as ``docs/bridge-protocol.md`` specifies it: every period it
samples the encoders (the plant's angles through an encoder calibration, counts relative to
power-up), sends a SENSOR frame, and applies the voltages of the last valid ACTUATOR frame
(clamped to the driver's limit) over the next period; without a valid ACTUATOR frame for
``watchdog_ms`` it applies 0 V and sets the watchdog flag, until the next one. Corrupt frames
are counted and dropped. :class:`DeviceEmulator` is that logic without I/O; :func:`main` runs
it on a pty whose slave is linked at ``--link`` (the port the bridge opens), in real time::

    python -m trms_bridge.emulator --link /tmp/trms-rig [--rate 1000] [--plant "{...}"] ...

The link is removed when the emulator stops, and recreated when it starts again, so a bridge
sees the port vanish and come back as it would with a USB cable.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
import tty

import numpy as np

from trms_common.lifetime import StopRequest, die_with_parent
from trms_plant.model import TrmsPlant
from trms_common.config import ConfigError
from trms_common.parameters import parse_yaml
from trms_plant.params import PlantConfig
from trms_common.timing import raise_priority
from trms_interface.faults import parse_faults

from . import protocol as pr
from .calibration import AxisCalibration, Calibration
from .faults import FaultSession
from .firmware import FirmwareDevice, FirmwareError

FIRMWARE = (1, 0)
SPIN_US = 150           # run(): the last part of the wait for a sample, on the CPU


class DeviceEmulator:
    """The rig's device in software: the plant core behind the serial protocol (SENSOR frames at
    ``rate_hz``, ACTUATOR frames applied, the device's watchdog), as the reference firmware
    behaves."""
    def __init__(self, plant: TrmsPlant, calibration: Calibration, rate_hz: int = 1000,
                 watchdog_ms: int = 50, u_limit: float = 2.5):
        self.plant = plant
        self.calibration = calibration
        self.rate_hz = int(rate_hz)
        self.period_us = int(round(1e6 / rate_hz))
        self.watchdog_us = int(watchdog_ms) * 1000
        self.u_limit = u_limit
        self.decoder = pr.FrameDecoder()
        self.reset()

    def reset(self) -> None:
        """Power-up."""
        self.plant.reset()
        self.power_cycle()

    def power_cycle(self) -> None:
        """The device restarts (the plant, the beam, goes on): its clock from 0, its state
        forgotten, a HELLO."""
        self.decoder.reset()
        self.k = 0
        self.seq = 0
        self.u = (0.0, 0.0)             # last valid ACTUATOR voltages
        self.applied = (0.0, 0.0)       # what the drivers applied over the last period
        self.last_actuator_us = None
        self.last_actuator_seq = 0
        self.enabled = False
        self.rx_error = False
        self.out = bytearray()
        self.actuator_frames = 0
        self.send(self.hello())

    @property
    def time_us(self) -> int:
        """The device's clock (us): samples times the period."""
        return self.k * self.period_us

    def hello(self) -> pr.Hello:
        """The HELLO frame the device answers a connection with."""
        return pr.Hello(pr.VERSION, FIRMWARE[0], FIRMWARE[1], 0, self.rate_hz,
                        self.watchdog_us // 1000, self.calibration.pitch.counts_per_turn,
                        self.calibration.yaw.counts_per_turn)

    def send(self, body) -> None:
        """Queue one frame to the host with the device's next sequence number."""
        self.out += pr.encode(body, self.seq)
        self.seq = (self.seq + 1) & 0xFFFF

    def receive(self, data: bytes) -> None:
        """Bytes from the host: actuator frames applied (clamped), hello requests answered,
        decoding errors counted."""
        errors = self.decoder.crc_errors + self.decoder.bad_headers
        for f in self.decoder.feed(data):
            body = f.body
            if isinstance(body, pr.Actuator):
                lim = self.u_limit
                u1 = min(max(body.main_mv * 1e-3, -lim), lim)
                u2 = min(max(body.tail_mv * 1e-3, -lim), lim)
                self.enabled = bool(body.flags & pr.ACT_ENABLE)
                self.u = (u1, u2) if self.enabled else (0.0, 0.0)
                self.last_actuator_us = self.time_us
                self.last_actuator_seq = f.seq
                self.actuator_frames += 1
            elif isinstance(body, pr.HelloRequest):
                self.send(self.hello())
        if self.decoder.crc_errors + self.decoder.bad_headers > errors:
            self.rx_error = True

    def watchdog(self) -> bool:
        """Whether the device's watchdog holds 0 V (no ACTUATOR frame for longer than
        ``watchdog_ms``)."""
        return (self.last_actuator_us is None
                or self.time_us - self.last_actuator_us > self.watchdog_us)

    def tick(self) -> bytes:
        """Sample k and the period after it (:meth:`measure`, then :meth:`advance`); returns
        the bytes to send."""
        out = self.measure()
        self.advance()
        return out

    def measure(self) -> bytes:
        """Sample k: the bytes to send now, SENSOR k (the state at t_k: what was applied up
        to now, the watchdog) after whatever else is queued. A device sends a sample as soon
        as it has taken it; the period's work (:meth:`advance`) comes after."""
        wd = self.watchdog()
        psi, phi = self.plant.measure()
        status = (pr.ST_WATCHDOG if wd else 0) | (pr.ST_RX_ERROR if self.rx_error else 0)
        if self.time_us < 1_000_000:
            status |= pr.ST_BOOT
        self.rx_error = False
        applied = self.applied
        self.send(pr.Sensor(self.time_us & 0xFFFFFFFF, self.calibration.pitch.counts(psi),
                            self.calibration.yaw.counts(phi),
                            int(round(applied[0] * 1000)), int(round(applied[1] * 1000)),
                            status, self.last_actuator_seq))
        out, self.out = bytes(self.out), bytearray()
        return out

    def advance(self) -> None:
        """The period [t_k, t_k+1) that :meth:`measure` opened: the allowed voltages (those
        of the last valid ACTUATOR frame received so far, 0 V once the watchdog has expired)
        applied, the plant stepped, k -> k+1."""
        u = (0.0, 0.0) if self.watchdog() else self.u
        self.plant.step(self.time_us * 1e-6, self.period_us * 1e-6, u[0], u[1])
        self.applied = u
        self.k += 1


def build_plant(plant_yaml: str, seed: int) -> TrmsPlant:
    """The emulated rig: a plant block (as in a scenario) given as YAML."""
    spec = parse_yaml(plant_yaml, '--plant') or {}
    if not isinstance(spec, dict):
        raise ConfigError('--plant: expected a mapping')
    # The device's encoders quantize (calibration.counts), not the model.
    spec = dict(spec, counts_per_turn=0)
    return TrmsPlant(PlantConfig.from_mapping(spec), np.random.default_rng(seed))


def open_pty(link: str) -> tuple:
    """A raw pty; its slave is linked at ``link``. Returns (master fd, slave fd)."""
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    tmp = f'{link}.tmp{os.getpid()}'
    os.symlink(os.ttyname(slave), tmp)
    os.replace(tmp, link)
    return master, slave


def exchange(device: DeviceEmulator, master: int, faults: FaultSession | None) -> bool:
    """One period on the pty ``master``: the sample first, then what the host sent meanwhile
    (a read of the pty can wait tens of microseconds for the kernel's tty worker), then the
    period's voltages (``device.advance()``); the link's bytes through ``faults`` if given.
    False when the sample's frame was lost (the host is not reading)."""
    if faults is not None:
        faults.before_sample()
    out = device.measure()
    if faults is not None:
        out = faults.outgoing(out)
    sent = True
    try:
        os.write(master, out)
    except (BlockingIOError, OSError):
        sent = False
    try:
        while True:
            data = os.read(master, 4096)
            if not data:
                break
            device.receive(data if faults is None else faults.incoming(data))
    except BlockingIOError:
        pass
    except OSError:             # EIO: nobody has the slave open right now
        pass
    device.advance()
    return sent


def close_pty(link: str, master: int, slave: int) -> None:
    """Close the pty's ends and remove ``link`` if it still points at this pty."""
    try:
        if os.path.islink(link) and os.readlink(link) == os.ttyname(slave):
            os.unlink(link)
    except OSError:
        pass
    os.close(master)
    os.close(slave)


def run(device: DeviceEmulator, link: str, duration: float = 0.0,
        spin_us: int = SPIN_US, clock=time.monotonic_ns, sleep=time.sleep,
        faults: FaultSession | None = None) -> dict:
    """Serve ``device`` on a pty linked at ``link`` in real time until SIGINT/SIGTERM or
    ``duration`` seconds; returns counters.

    A device's timer interrupt takes each sample on time; a sleeping process here wakes
    90-300 us late (and the host would see that lateness as latency). So the loop sleeps until
    ``spin_us`` before the sample instant and waits the rest on the CPU: about
    ``spin_us`` / period of a core.

    Counters: ``late_ticks``, samples taken more than a period after their instant (the loop
    was held up that long); ``sent_late_quarter`` / ``sent_late_half``, samples sent more than
    a quarter / half a period after their instant, and ``send_slip_max_us``, the worst: a
    device's timer does not slip, so whatever the host sees of these is this stand-in's, not
    the graph's.

    ``faults`` (:class:`~trms_bridge.faults.FaultSession`): the link's bytes go through it and
    it may restart the device; its counters join the run's, with ``start_monotonic_ns`` (the
    run's start on the machine's monotonic clock, to place a host's events on the run's
    time)."""
    stop = StopRequest().install()
    if not die_with_parent():
        return {'samples': 0}
    master, slave = open_pty(link)
    dropped = late = quarter = half = slip_max = 0
    period, spin = device.period_us * 1000, max(0, int(spin_us)) * 1000
    try:
        start = clock()
        k = 0                           # samples since the start (a device restart keeps it)
        while not stop and (duration <= 0 or k * device.period_us < duration * 1e6):
            deadline = start + k * period
            k += 1
            wait = deadline - clock()
            if wait > spin:
                sleep((wait - spin) * 1e-9)
            elif -wait > period:
                late += 1
            now = clock()
            while now < deadline:
                now = clock()
            slip = now - deadline
            if slip * 4 > period:
                quarter += 1
                half += slip * 2 > period
            if slip > slip_max:
                slip_max = slip
            dropped += not exchange(device, master, faults)
    finally:
        close_pty(link, master, slave)
        stop.restore()
    out = {'samples': k, 'dropped_frames': dropped, 'late_ticks': late,
           'sent_late_quarter': quarter, 'sent_late_half': half,
           'send_slip_max_us': slip_max // 1000,
           'actuator_frames': device.actuator_frames, **device.decoder.counters()}
    if faults is not None:
        out.update(faults.counters(), start_monotonic_ns=start)
    return out


def main(argv=None) -> int:
    """``python -m trms_bridge.emulator --link PATH``: the device behind a pseudo-terminal,
    until stopped."""
    ap = argparse.ArgumentParser(prog='trms_bridge.emulator',
                                 description='The TRMS device (plant model) behind a pty.')
    ap.add_argument('--link', required=True, help='path of the port to create (a symlink)')
    ap.add_argument('--rate', type=int, default=1000, help='SENSOR frames per second')
    ap.add_argument('--watchdog-ms', type=int, default=50, help='device watchdog (ms)')
    ap.add_argument('--plant', default='{}',
                    help='the emulated rig: a scenario plant block as YAML, e.g. '
                         '"{parameter_set: seed, noise_std: 5e-4}"')
    ap.add_argument('--seed', type=int, default=0, help='random seed (encoder noise, gusts)')
    ap.add_argument('--counts-per-turn', type=int, default=4096, help='encoder resolution')
    ap.add_argument('--pitch-offset', type=int, default=0,
                    help='pitch count at the model zero (what the host must calibrate away)')
    ap.add_argument('--yaw-sign', type=int, default=1, help='yaw encoder direction (1 or -1)')
    ap.add_argument('--duration', type=float, default=0.0, help='stop after this (s; 0: never)')
    ap.add_argument('--rt-priority', type=int, default=0,
                    help='SCHED_FIFO priority, if permitted (0: normal): a device keeps its own '
                         'clock whatever the computer does')
    ap.add_argument('--device', choices=['python', 'firmware'], default='python',
                    help='the device logic: this emulator\'s (python) or the reference '
                         'firmware\'s C core (firmware: built with make on first use)')
    ap.add_argument('--faults', default='',
                    help="faults to inject on the link and the encoders: a scenario's faults "
                         'list as YAML, e.g. "[{kind: stall, t0: 2, duration: 0.2, direction: '
                         'to_device}]" (trms_bridge.faults)')
    ap.add_argument('--audit', action='store_true',
                    help='audit the link without faults: that no period is driven with a '
                         'voltage the host did not send, and when the outputs went to 0 V '
                         '(as --faults does; in the counters printed at the end)')
    ap.add_argument('--spin-us', type=int, default=SPIN_US,
                    help='wait the last microseconds before a sample on the CPU, not asleep, so '
                         'that samples go out on time as a device\'s would (0: sleep only)')
    args = ap.parse_args(argv)
    try:
        cal = Calibration(AxisCalibration(args.counts_per_turn, 1, args.pitch_offset),
                          AxisCalibration(args.counts_per_turn, args.yaw_sign, 0))
        make = FirmwareDevice if args.device == 'firmware' else DeviceEmulator
        device = make(build_plant(args.plant, args.seed), cal, args.rate, args.watchdog_ms)
        faults = None
        if args.faults or args.audit:
            faults = FaultSession(device, parse_faults(parse_yaml(args.faults, '--faults'),
                                                       '--faults'),
                                  np.random.default_rng([args.seed, 38]))
    except (ConfigError, FirmwareError) as exc:
        print(f'trms_bridge.emulator: error: {exc}', file=sys.stderr)
        return 2
    if not math.isfinite(args.duration) or args.rate <= 0:
        print('trms_bridge.emulator: error: bad --rate or --duration', file=sys.stderr)
        return 2
    print(f'emulator: plant {device.plant.params.name}/{device.plant.config.fidelity} at '
          f'{args.rate} Hz on {args.link}, device logic: {args.device}', flush=True)
    sched = raise_priority(args.rt_priority)
    if args.rt_priority and sched.startswith('normal'):
        print(f'emulator: --rt-priority {args.rt_priority}: {sched}', flush=True)
    if faults is not None:
        print(f'emulator: faults: {args.faults or "none"} (the link audited)', flush=True)
    counters = run(device, args.link, args.duration, args.spin_us, faults=faults)
    print(f'emulator: stopped: {counters}', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
