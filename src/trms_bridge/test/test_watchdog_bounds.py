"""The two watchdogs of the rig path, on a driven clock: no pty, no scheduler, no jitter.

Their bound is a property of their logic, so it is tested exactly here, for any timeout, rate
and instant of the last command:

- the device (emulator firmware) applies 0 V from the first tick more than ``watchdog_ms``
  after the tick that took the last valid ACTUATOR frame, that is within the timeout plus one
  period of it, and not a tick earlier;
- the host supervisor (bridge core) sends 0 V in the ACTUATOR frame of the first sample more
  than ``watchdog_timeout`` after the last valid command arrived: within the timeout plus one
  period of that arrival, and never before the timeout.

The graph test in ``test/test_bridge_graph.py`` checks the same behaviour end to end (not
before the timeout, zeroed while the controller is silent), without a wall-clock bound.
"""
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from trms_bridge import protocol as pr
from trms_bridge.calibration import Calibration
from trms_bridge.core import BridgeCore
from trms_bridge.emulator import DeviceEmulator
from trms_plant.model import TrmsPlant
from trms_plant.params import PlantConfig
from trms_interface.safety import SafetyConfig


def device(rate_hz, watchdog_ms):
    plant = TrmsPlant(PlantConfig.from_mapping({'counts_per_turn': 0, 'locked': 'yaw'}),
                      np.random.default_rng(0))
    return DeviceEmulator(plant, Calibration(), rate_hz=rate_hz, watchdog_ms=watchdog_ms)


@settings(max_examples=60, deadline=None)
@given(rate_hz=st.sampled_from([250, 500, 1000, 2000]), watchdog_ms=st.integers(5, 120),
       last=st.integers(1, 60))
def test_device_zeroes_within_its_timeout_plus_one_period_and_not_before(rate_hz, watchdog_ms,
                                                                         last):
    dev = device(rate_hz, watchdog_ms)
    dec = pr.FrameDecoder()
    dec.feed(dev.out)                       # HELLO
    dev.out.clear()
    period_us = dev.period_us
    applied = []                            # (tick k, V over [t_k, t_k+1) as frame k+1 says)
    for k in range(last + 2 * watchdog_ms * 1000 // period_us + 5):
        if k <= last:                       # a valid frame before each tick up to `last`
            dev.receive(pr.encode(pr.Actuator(1500, 0, pr.ACT_ENABLE), k))
        for f in dec.feed(dev.tick()):
            if isinstance(f.body, pr.Sensor) and k > 0:
                applied.append((k - 1, f.body.applied_main_mv))
    taken_us = last * period_us             # the device took the last frame at tick `last`
    zero_k = next(k for k, mv in applied if k > last and mv == 0)
    delay_us = zero_k * period_us - taken_us
    assert watchdog_ms * 1000 < delay_us <= watchdog_ms * 1000 + period_us
    assert all(mv == 1500 for k, mv in applied if 0 < k < zero_k)
    assert all(mv == 0 for k, mv in applied if k >= zero_k)


@settings(max_examples=200, deadline=None)
@given(period_ms=st.sampled_from([0.5, 1.0, 2.0, 4.0]), timeout=st.floats(0.005, 0.3),
       phase=st.floats(0.0, 1.0, exclude_max=True), last=st.integers(1, 200))
def test_host_supervisor_zeroes_within_its_timeout_plus_one_period_and_not_before(
        period_ms, timeout, phase, last):
    period = period_ms * 1e-3
    core = BridgeCore(Calibration(), SafetyConfig(watchdog_timeout=timeout))
    t_cmd = None
    frames = []                             # (sample time, ACTUATOR main_mv)
    dec = pr.FrameDecoder()
    for k in range(last + int(2 * timeout / period) + 5):
        t = k * period
        s = core.on_sensor(pr.Sensor(k * int(period * 1e6), 0, 0, 0, 0, 0, 0), t, 10**9)
        (a,) = dec.feed(s.actuator)
        frames.append((t, a.body.main_mv))
        if k < last:                        # a command arrives `phase` periods after sample k
            t_cmd = t + phase * period
            core.command(t_cmd, 0, 1.2, 0.0)
    t_zero = next(t for t, mv in frames if t > t_cmd and mv == 0)
    delay = t_zero - t_cmd
    assert timeout < delay <= timeout + period + 1e-12
    assert all(mv == 1200 for t, mv in frames if t_cmd < t < t_zero)
    assert core.safety.watchdog and core.safety.watchdog_trips == 1


def test_host_supervisor_bound_holds_on_a_jittered_sample_clock():
    """Samples late by up to half a period (a busy host): the zeroing sample is still the first
    one more than the timeout after the last command, so the delay is within the timeout plus
    the largest gap between two samples."""
    rng = np.random.default_rng(7)
    period, timeout = 1e-3, 0.1
    core = BridgeCore(Calibration(), SafetyConfig(watchdog_timeout=timeout))
    times = np.arange(400) * period + rng.uniform(0, 0.5 * period, 400)
    dec = pr.FrameDecoder()
    t_cmd, out = None, []
    for k, t in enumerate(times):
        (a,) = dec.feed(core.on_sensor(pr.Sensor(k * 1000, 0, 0, 0, 0, 0, 0), float(t),
                                       10**9).actuator)
        out.append((float(t), a.body.main_mv))
        if k < 100:
            t_cmd = float(t) + 0.3e-3
            core.command(t_cmd, 0, 1.0, 0.0)
    t_zero = next(t for t, mv in out if t > t_cmd and mv == 0)
    gap = np.max(np.diff(times))
    assert timeout < t_zero - t_cmd <= timeout + gap + 1e-12
    assert math.isclose(min(t for t, mv in out if t > t_cmd and t - t_cmd > timeout), t_zero)
