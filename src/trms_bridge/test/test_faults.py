"""The fault matrix of the rig path on a driven clock: the device (the emulator's logic and the
reference firmware's C core) and the bridge's core joined by a link that the injector
(``trms_bridge.faults``) corrupts, stalls or cuts, sample by sample, with no pty, no scheduler
and no jitter. What each test holds is the reaction ``docs/hardware.md`` promises for that
fault; ``bench/faults.py`` runs the same matrix through the real graph.
"""
import math

import numpy as np
import pytest

from trms_bridge import protocol as pr
from trms_bridge.calibration import Calibration
from trms_bridge.core import BridgeCore
from trms_bridge.emulator import DeviceEmulator
from trms_bridge.faults import FaultSession
from trms_interface.faults import parse_faults
from trms_bridge.firmware import FirmwareDevice, FirmwareError
from trms_common.config import ConfigError
from trms_interface.safety import SafetyConfig
from trms_plant.model import TrmsPlant
from trms_plant.params import PlantConfig

RATE, WATCHDOG_MS = 1000, 50
PERIOD = 1.0 / RATE


def _firmware_available() -> bool:
    try:
        from trms_bridge import firmware
        firmware.library()
        return True
    except (FirmwareError, OSError):
        return False


DEVICES = ['python', pytest.param('firmware', marks=pytest.mark.skipif(
    not _firmware_available(), reason='the firmware cannot be built here (make, a C compiler)'))]


class Rig:
    """A device behind the faulty link, the bridge's core in front of it, and a controller
    that answers every sample the host receives (``command(t, angles)`` -> volts). ``run``
    steps it; ``applied`` keeps, per sample, (run time s, main mV, tail mV) as the device
    reported it before the link."""

    def __init__(self, faults, device='python', seed=0, watchdog_timeout=0.1, plant=None,
                 safety=None):
        plant = TrmsPlant(PlantConfig.from_mapping(dict(
            {'counts_per_turn': 0, 'locked': 'yaw', 'noise_std': 0.0}, **(plant or {}))),
            np.random.default_rng(seed))
        make = FirmwareDevice if device == 'firmware' else DeviceEmulator
        self.dev = make(plant, Calibration(), RATE, WATCHDOG_MS)
        self.session = FaultSession(self.dev, parse_faults(faults), np.random.default_rng(seed))
        self.core = BridgeCore(Calibration(), SafetyConfig(watchdog_timeout=watchdog_timeout,
                                                           **(safety or {})))
        self.host_rx = pr.FrameDecoder()
        self.clean = pr.FrameDecoder()
        self.applied = []
        self.sent_enabled = []          # per ACTUATOR frame sent: (run time, enabled)
        self.received = {}              # seq -> SENSOR body, as the host decoded it
        self.device_sent = {}           # seq -> SENSOR body, as the device sent it
        self.backlog = b''
        self.k = 0

    def run(self, seconds, command=lambda t, y: (1.0, 0.0), host=lambda t: 'on'):
        """``host(t)``: 'on' (reads and answers), 'off' (gone: reads and sends nothing) or
        'paused' (starved: the device's bytes wait for it, nothing goes out)."""
        for _ in range(int(round(seconds * RATE))):
            t = self.k * PERIOD
            self.session.before_sample()
            raw = self.dev.measure()
            for f in self.clean.feed(raw):
                if isinstance(f.body, pr.Sensor):
                    self.device_sent[f.seq] = f.body
                    if self.k > 0:
                        self.applied.append((t, f.body.applied_main_mv, f.body.applied_tail_mv))
            wire = self.session.outgoing(raw)
            state = host(t)
            out = b''
            if state == 'paused':
                self.backlog += wire
            elif state == 'on':
                wire, self.backlog = self.backlog + wire, b''
                # the bridge takes what came, then the controller answers (a node of its
                # own): after a backlog, the bridge has taken every waiting sample first
                taken = []
                for f in self.host_rx.feed(wire):
                    if not isinstance(f.body, pr.Sensor):
                        continue
                    self.received[f.seq] = f.body
                    s = self.core.on_sensor(f.body, t, int(t * 1e9))
                    if s.actuator is not None:
                        out += self._sent(t, s.actuator)
                    taken.append(s)
                for s in taken:
                    self.core.command(t, s.stamp_ns, *command(t, s.angles))
                    r = self.core.reply(t, s.stamp_ns)
                    if r is not None:
                        out += self._sent(t, r)
            self.dev.receive(self.session.incoming(out))
            self.dev.advance()
            self.k += 1
        return self

    def _sent(self, t, frame):
        for f in pr.FrameDecoder().feed(frame):
            self.sent_enabled.append((t, bool(f.body.flags & pr.ACT_ENABLE)))
        return frame

    def first_off_after(self, t0):
        """The first run time at or after ``t0`` whose period had 0 V on both rotors."""
        return next(t for t, m, n in self.applied if t >= t0 and m == 0 and n == 0)

    def on_during(self, t0, t1):
        return [t for t, m, n in self.applied if t0 <= t < t1 and (m, n) != (0, 0)]


def test_the_faults_block_is_checked_with_the_entry_and_key_named():
    assert parse_faults([{'kind': 'stall', 't0': 1, 'duration': 0.2}])[0].direction == 'to_host'
    for bad, what in (([{'kind': 'melt', 't0': 1}], 'faults[0].kind'),
                      ([{'kind': 'stall', 't0': 1}], 'faults[0].duration'),
                      ([{'kind': 'bit_errors', 't0': 0, 'ber': 2}], 'faults[0].ber'),
                      ([{'kind': 'reset'}], 'faults[0].t0'),
                      ([{'kind': 'reset', 't0': 1, 'axis': 'yaw'}], 'faults[0]: reset takes no'),
                      ({'kind': 'reset'}, 'expected a list')):
        with pytest.raises(ConfigError, match=what.replace('[', r'\[').replace(']', r'\]')):
            parse_faults(bad)


@pytest.mark.parametrize('device', DEVICES)
@pytest.mark.parametrize('ber', [1e-3, 1e-4])
def test_bit_errors_both_ways_never_apply_or_publish_a_corrupted_frame(device, ber):
    rig = Rig([{'kind': 'bit_errors', 't0': 0.0, 'ber': ber}], device, seed=3)
    rig.run(4.0, command=lambda t, y: (1.0 + 0.5 * math.sin(7 * t), -0.8))
    audit, inj = rig.session.audit, rig.session.injector
    assert inj.flipped['to_host'] > 0 and inj.flipped['to_device'] > 0
    assert audit.checked > 3000
    assert audit.corrupted_applied == 0
    # every SENSOR frame the host took is the device's, bit for bit
    assert len(rig.received) > 3000
    assert all(rig.device_sent[seq] == body for seq, body in rig.received.items())
    # and the drops are counted on both sides
    host, dev = rig.host_rx.counters(), rig.dev.decoder.counters()
    if ber >= 1e-3:
        assert host['crc_errors'] + host['bad_headers'] > 0
        assert dev['crc_errors'] + dev['bad_headers'] > 0
    # a frame lost is one failing its CRC or header, or one whose start the decoder could not
    # find (its sync bytes hit: skipped over, 27 bytes a SENSOR frame)
    lost = len(rig.device_sent) - len(rig.received)
    counted = host['crc_errors'] + host['bad_headers']
    assert counted <= lost <= counted + host['skipped_bytes'] // 20 + 1


@pytest.mark.parametrize('device', DEVICES)
@pytest.mark.parametrize('direction', ['to_device', 'to_host'])
@pytest.mark.parametrize('stall_ms', [20, 60, 200])
def test_a_stall_holds_below_the_watchdog_and_zeroes_within_it_plus_a_period_above(
        device, direction, stall_ms):
    t0 = 1.0
    rig = Rig([{'kind': 'stall', 't0': t0, 'duration': stall_ms / 1000,
                'direction': direction}], device)
    rig.run(2.0)
    t1 = t0 + stall_ms / 1000
    if stall_ms < WATCHDOG_MS:
        assert not [t for t, m, n in rig.applied if t >= 0.1 and m == 0]
    else:
        off = rig.first_off_after(t0)
        assert WATCHDOG_MS / 1000 <= off - t0 <= WATCHDOG_MS / 1000 + PERIOD + 1e-9
        assert not rig.on_during(off, t1)
        # the audit's measure of it (bench/faults.py's bound): from the device's last command
        # to the first period at 0 V, within (watchdog, watchdog + a period]
        since = rig.session.audit.off_after_rx_us[-1] - PERIOD * 1e6
        assert WATCHDOG_MS * 1000 < since <= WATCHDOG_MS * 1000 + PERIOD * 1e6
    # the device's watchdog does not latch: the first frame after the stall drives again
    back = next(t for t, m, n in rig.applied if t >= t1 and m != 0)
    assert back - t1 <= 2 * PERIOD + 1e-9
    assert not rig.core.safety.faulted


@pytest.mark.parametrize('device', DEVICES)
def test_the_host_gone_leaves_the_device_at_zero_volts_within_its_watchdog(device):
    t0 = 1.0
    rig = Rig([], device)
    rig.run(2.0, host=lambda t: 'on' if t < t0 else 'off')
    off = rig.first_off_after(t0)
    assert WATCHDOG_MS / 1000 <= off - t0 <= WATCHDOG_MS / 1000 + PERIOD + 1e-9
    assert not rig.on_during(off, 2.0)


@pytest.mark.parametrize('device', DEVICES)
def test_a_device_reset_is_latched_and_nothing_drives_with_the_stale_zero(device):
    t0 = 1.2                        # past the device's first second (its BOOT flag)
    rig = Rig([{'kind': 'reset', 't0': t0}], device, plant={'locked': 'none'})
    rig.run(0.5, command=lambda t, y: (1.6, 0.0))
    rig.run(2.0, command=lambda t, y: (1.6, 0.0))       # the beam is up when the device resets
    core = rig.core
    assert rig.session.injector.resets_done == 1
    assert core.restarts == 1 and core.rehome and core.safety.device
    assert 'restarted' in core.safety.fault_text()
    assert not rig.on_during(t0, 2.5)
    # every frame after the restart went out disabled
    assert not [t for t, on in rig.sent_enabled if t >= t0 and on]
    ok, _ = core.reset_faults(2.5)
    assert ok and not core.safety.faulted


@pytest.mark.parametrize('device', DEVICES)
def test_an_encoder_glitch_faults_to_zero_volts_before_the_controller_can_chase_it(device):
    t0 = 1.0
    rig = Rig([{'kind': 'encoder_glitch', 't0': t0, 'axis': 'pitch', 'counts': 300}], device)
    chased = []

    def controller(t, y):
        if abs(y[0]) > 0.2:
            chased.append(t)
        return (1.0, 0.0)
    rig.run(1.5, command=controller)
    s = rig.core.safety
    assert s.implausible and 'pitch moved' in s.implausible_why
    off = rig.first_off_after(t0)
    assert off - t0 <= PERIOD + 1e-9            # the glitched sample's own period is 0 V
    assert not rig.on_during(off, 1.5)
    assert chased == [pytest.approx(t0)]        # the one sample the controller saw, not applied


@pytest.mark.parametrize('device', DEVICES)
def test_a_stuck_encoder_under_a_saturated_rotor_faults_to_zero_volts(device):
    t0 = 0.5
    rig = Rig([{'kind': 'encoder_stuck', 't0': t0, 'axis': 'pitch', 'duration': 0.0}], device,
              plant={'locked': 'none'})
    # from t0 a controller asks for more than the rotor gives: full voltage, and the reading
    # does not move
    rig.run(3.0, command=lambda t, y: (1.2 if t < t0 else 5.0, 0.0))
    s = rig.core.safety
    assert s.implausible and 'stuck' in s.implausible_why
    off = rig.first_off_after(t0)
    timeout = SafetyConfig().stuck_timeout
    assert timeout <= off - t0 <= timeout + 3 * PERIOD
    assert not rig.on_during(off, 3.0)


@pytest.mark.parametrize('device', DEVICES)
@pytest.mark.parametrize('pause_ms', [60, 150])
def test_a_starved_host_zeroes_the_device_and_resumes_on_the_next_command(device, pause_ms):
    """The whole host held up (the bridge and the controller, a competing process of a higher
    priority): the device's watchdog puts 0 V after watchdog_ms. When the host runs again the
    bridge takes the samples that waited before any command comes; a pause longer than its
    own watchdog_timeout (0.1 s) is not the controller's silence: no latched fault, 0 V until
    the controller answers, then the loop resumes."""
    rig = Rig([], device)
    t1 = 1.0 + pause_ms / 1000
    rig.run(2.0, host=lambda t: 'paused' if 1.0 <= t < t1 else 'on')
    off = rig.first_off_after(1.0)
    assert WATCHDOG_MS / 1000 <= off - 1.0 <= WATCHDOG_MS / 1000 + PERIOD + 1e-9
    assert rig.on_during(t1, t1 + 2 * PERIOD + 1e-9)
    assert not rig.core.safety.faulted
    assert rig.core.sample_gaps == (1 if pause_ms > 100 else 0)


@pytest.mark.parametrize('device', DEVICES)
def test_a_starved_controller_trips_the_host_watchdog_which_latches(device):
    """The controller held up for 150 ms while the bridge runs: the host's watchdog (0.1 s)
    sends 0 V and latches (latch_watchdog) until /trms/reset_faults."""
    rig = Rig([], device)
    rig.run(2.0, command=lambda t, y: (math.nan, math.nan) if 1.0 <= t < 1.15 else (1.0, 0.0))
    s = rig.core.safety
    assert s.watchdog and s.rejected == 150
    off = rig.first_off_after(1.0)
    assert 0.1 <= off - 1.0 <= 0.1 + 2 * PERIOD + 1e-9
    assert not rig.on_during(off, 2.0)
    ok, _ = rig.core.reset_faults(2.0)
    rig.run(0.1)
    assert ok and rig.on_during(2.0, 2.1)
