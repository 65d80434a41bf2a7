"""Calibration, the bridge core and the device emulator's logic, without ports or ROS."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trms_bridge import protocol as pr
from trms_bridge.calibration import AxisCalibration, Calibration
from trms_bridge.core import BridgeCore, ClockSync, hello_mismatches
from trms_bridge.emulator import DeviceEmulator
from trms_plant.model import TrmsPlant
from trms_common.config import ConfigError
from trms_plant.params import PlantConfig
from trms_interface.safety import SafetyConfig


@settings(max_examples=200, deadline=None)
@given(st.integers(64, 100000), st.sampled_from([1, -1]), st.integers(-10**6, 10**6),
       st.floats(-3.0, 3.0))
def test_counts_and_angles_invert_within_one_count(cpt, sign, offset, angle):
    cal = AxisCalibration(cpt, sign, offset)
    assert abs(cal.angle(cal.counts(angle)) - angle) <= cal.rad_per_count / 2 + 1e-12


def test_zeroing_takes_the_median_at_rest_and_refuses_a_moving_beam():
    cal = AxisCalibration(4096, 1, 0)
    assert cal.zeroed([1233, 1234, 1234, 1235]).offset == 1234
    with pytest.raises(ConfigError, match='moved'):
        cal.zeroed([1200, 1234])
    with pytest.raises(ConfigError):
        AxisCalibration(4096, 0, 0)
    with pytest.raises(ConfigError, match='calibration.yaw'):
        Calibration.from_mapping({'yaw': {'sign': 2}})


def test_clock_sync_follows_the_least_delayed_frame_and_unwraps():
    sync = ClockSync(drift_ppm=0.0)
    host0 = 10**18
    delays = [300, 100, 800, 100, 250]
    stamps = [sync.host_ns(k * 1000, host0 + k * 10**6 + d) for k, d in enumerate(delays)]
    # after the 100 ns frame, every stamp is device time + the smallest offset
    assert [s - host0 for s in stamps[1:]] == [k * 10**6 + 100 for k in range(1, 5)]
    sync = ClockSync()
    a = sync.device_ns(2**32 - 1000)
    b = sync.device_ns(500)
    assert b - a == 1500 * 1000


def test_the_clock_sync_finding_a_quicker_frame_is_no_encoder_glitch():
    # Ten frames read 0.95 ms late, then one on time: the host stamps of two samples a period
    # apart come 50 us apart. The beam moves a count per period (1.5 rad/s, far below
    # max_rate): no fault, whatever the stamps do; a real jump of 100 counts still is one.
    core = BridgeCore(Calibration(), SafetyConfig(u_max=2.5, watchdog_timeout=0.1))
    host0 = 10**18
    core.command(0.0, 0, 1.0, 0.0)
    stamps = []
    for k in range(12):
        late = 950_000 if k < 10 else 0
        s = core.on_sensor(sensor(k, (k, 0)), k * 1e-3, host0 + k * 10**6 + late)
        stamps.append(s.stamp_ns)
    assert stamps[10] - stamps[9] == 50_000             # what the stamps did
    assert not core.safety.implausible, core.safety.implausible_why
    core.on_sensor(sensor(12, (112, 0)), 12e-3, host0 + 12 * 10**6)
    assert core.safety.implausible and 'pitch moved' in core.safety.implausible_why


def make_core(timeout=0.05, latch=True):
    return BridgeCore(Calibration(), SafetyConfig(u_max=2.5, watchdog_timeout=timeout,
                                                  latch_watchdog=latch))


def sensor(k, counts=(0, 0), applied=(0, 0), status=0):
    return pr.Sensor(k * 1000, counts[0], counts[1], applied[0], applied[1], status, 0)


def wire(frame):
    (f,) = pr.FrameDecoder().feed(frame)
    return f.body


def test_core_commands_reach_the_wire_clamped_and_the_watchdog_zeroes_them():
    core = make_core()
    core.command(0.0, 0, 1.0, 9.0)
    s = core.on_sensor(sensor(0), 0.001, 10**9)
    a = wire(s.actuator)
    assert (a.main_mv, a.tail_mv) == (1000, 2500) and a.flags & pr.ACT_ENABLE
    core.command(0.002, 0, math.nan, 0.0)           # rejected: the old command stays
    assert wire(core.on_sensor(sensor(1), 0.003, 10**9).actuator).main_mv == 1000
    # no valid command since t = 0: the first sample after 50 ms goes to 0 V, latched
    assert wire(core.on_sensor(sensor(49), 0.0495, 10**9).actuator).main_mv == 1000
    a = wire(core.on_sensor(sensor(50), 0.0505, 10**9).actuator)
    assert (a.main_mv, a.tail_mv, a.flags & pr.ACT_ENABLE) == (0, 0, 0)
    core.command(0.06, 0, 1.0, 1.0)
    assert wire(core.on_sensor(sensor(61), 0.061, 10**9).actuator).main_mv == 0
    ok, _ = core.reset_faults(0.07)
    assert ok
    a = wire(core.on_sensor(sensor(71), 0.071, 10**9).actuator)
    assert a.flags & pr.ACT_CLEAR and a.main_mv == 0      # re-armed by the next command
    core.command(0.072, 0, 1.0, 1.0)
    assert wire(core.on_sensor(sensor(73), 0.073, 10**9).actuator).main_mv == 1000


def test_core_reports_the_device_applied_voltage_for_the_previous_period():
    core = make_core()
    s0 = core.on_sensor(sensor(0), 0.0, 5 * 10**9)
    s1 = core.on_sensor(sensor(1, applied=(1200, -300)), 0.001, 5 * 10**9 + 10**6)
    assert s0.applied is None
    assert s1.applied == (s0.stamp_ns, 1.2, -0.3)
    assert s1.stamp_ns - s0.stamp_ns == 10**6


def plant(**cfg):
    return TrmsPlant(PlantConfig.from_mapping(dict({'counts_per_turn': 0}, **cfg)),
                     np.random.default_rng(0))


def test_emulator_applies_valid_frames_clamps_and_trips_its_watchdog():
    dev = DeviceEmulator(plant(), Calibration(), rate_hz=1000, watchdog_ms=20, u_limit=2.5)
    dec = pr.FrameDecoder()
    (hello,) = dec.feed(dev.out)
    assert isinstance(hello.body, pr.Hello) and hello.body.rate_hz == 1000
    dev.out.clear()
    dev.receive(pr.encode(pr.Actuator(3000, -1000, pr.ACT_ENABLE), 1))
    frames = [dec.feed(dev.tick())[0].body for _ in range(40)]
    assert frames[1].applied_main_mv == 2500 and frames[1].applied_tail_mv == -1000
    assert not frames[20].status & pr.ST_WATCHDOG
    assert frames[22].status & pr.ST_WATCHDOG and frames[23].applied_main_mv == 0
    bad = bytearray(pr.encode(pr.Actuator(1000, 1000, pr.ACT_ENABLE), 2))
    bad[8] ^= 0x40
    dev.receive(bytes(bad))
    f = dec.feed(dev.tick())[0].body
    assert f.status & pr.ST_RX_ERROR and f.status & pr.ST_WATCHDOG
    assert dev.decoder.crc_errors == 1


def test_emulator_and_core_close_the_loop_like_the_plant():
    """Through the wire both ways, the pitch follows the plant driven directly (yaw locked,
    else the cross reaction swings the beam out of the angle envelope and the supervisor
    rightly cuts the power)."""
    dev = DeviceEmulator(plant(locked='yaw'), Calibration(), rate_hz=1000, watchdog_ms=50)
    ref = plant(locked='yaw')
    core = make_core(timeout=0.1)
    dec = pr.FrameDecoder()
    for k in range(3000):
        for f in dec.feed(dev.tick()):
            if isinstance(f.body, pr.Sensor):
                core.command(k * 1e-3, 0, 1.0, 0.0)
                dev.receive(core.on_sensor(f.body, k * 1e-3, 10**9).actuator)
        ref.step(k * 1e-3, 1e-3, 1.0 if k else 0.0, 0.0)
    assert not core.safety.faulted
    assert np.array_equal(dev.plant.x, ref.x)               # the same voltages, bit for bit
    psi = core.angles[0]                                    # sample 2999, one count
    assert psi > 0.05 and abs(psi - dev.plant.x[0]) < 2 * math.pi / 4096 + 1e-3


def test_a_command_goes_out_at_once_and_each_sample_gets_one_actuator_frame():
    """The frame for the period after sample k leaves when the command answering k comes, so
    the device has it before sample k+1; a command that comes after sample k+1 rides on that
    sample's frame instead. One ACTUATOR frame per SENSOR frame either way."""
    core = make_core()
    s0 = core.on_sensor(sensor(0), 0.0, 10**9)
    assert wire(s0.actuator).main_mv == 0                   # no command yet: the held 0 V
    core.command(0.0004, s0.stamp_ns, 1.0, -0.5)
    a = wire(core.reply(0.0004, s0.stamp_ns))               # at once, for [t_1, t_2)
    assert (a.main_mv, a.tail_mv, a.flags & pr.ACT_ENABLE) == (1000, -500, pr.ACT_ENABLE)
    assert core.reply(0.0005, s0.stamp_ns) is None          # not twice
    s1 = core.on_sensor(sensor(1), 0.001, 10**9 + 10**6)
    assert s1.actuator is None                              # went out with the command
    s2 = core.on_sensor(sensor(2), 0.002, 10**9 + 2 * 10**6)  # no answer to sample 1 yet
    assert wire(s2.actuator).main_mv == 1000                # the last command, held
    core.command(0.0021, s1.stamp_ns, 2.0, 0.0)             # answers sample 1: too late
    assert core.reply(0.0021, s1.stamp_ns) is None
    assert wire(core.on_sensor(sensor(3), 0.003, 10**9 + 3 * 10**6).actuator).main_mv == 2000
    assert core.late_commands == 2                          # samples 1 and 2


def test_emulator_applies_a_frame_read_after_the_sample_over_the_period_it_opens():
    """The emulator's loop: sample k out, then the host's frames, then the period: a frame
    that came before the period starts drives it, and SENSOR k+1 reports it applied."""
    dev = DeviceEmulator(plant(), Calibration(), rate_hz=1000, watchdog_ms=20, u_limit=2.5)
    dec = pr.FrameDecoder()
    dec.feed(dev.measure())                                 # HELLO and SENSOR 0
    dev.receive(pr.encode(pr.Actuator(1200, 300, pr.ACT_ENABLE), 1))
    dev.advance()
    assert dev.applied == (1.2, 0.3)
    (s1,) = dec.feed(dev.measure())
    assert (s1.body.applied_main_mv, s1.body.applied_tail_mv) == (1200, 300)
    assert s1.body.last_actuator_seq == 1


def _hello(rate=1000, pitch=4096, yaw=4096, protocol=pr.VERSION):
    return pr.Hello(protocol, 1, 0, 0, rate, 50, pitch, yaw)


def test_a_hello_that_matches_the_bridge_says_nothing_and_one_that_differs_names_each_field():
    cal = Calibration(AxisCalibration(4096, 1, 0), AxisCalibration(4096, 1, 0))
    assert hello_mismatches(_hello(), 1000, cal) == []
    got = hello_mismatches(_hello(rate=500, yaw=2048), 1000, cal)
    assert [level for level, _ in got] == ['warning', 'warning']
    assert 'rate_hz 500, the bridge is set to 1000' in got[0][1]
    assert 'yaw counts per turn 2048, the bridge is set to 4096' in got[1][1]
    assert hello_mismatches(_hello(protocol=2), 1000, cal) == [
        ('error', 'device speaks protocol 2, the bridge 1')]
