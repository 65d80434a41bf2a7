"""The emulator's real-time loop on a driven clock: its lateness counters say how late each
sample went out, so that a bench can tell the stand-in's lateness from the graph's."""
import os

import numpy as np

from trms_bridge import emulator as em
from trms_bridge.calibration import Calibration
from trms_plant.model import TrmsPlant
from trms_plant.params import PlantConfig


class DrivenClock:
    """monotonic_ns and sleep: each look costs 1 us; a sleep oversleeps by what ``extra``
    gives for the sample the loop is waiting for."""

    def __init__(self, device, extra_ns: dict):
        self.t, self.device, self.extra = 10**9, device, extra_ns

    def clock(self) -> int:
        self.t += 1000
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += int(seconds * 1e9) + self.extra.get(self.device.k, 0)


def test_samples_sent_late_are_counted_by_how_late(tmp_path):
    plant = TrmsPlant(PlantConfig.from_mapping({'counts_per_turn': 0}), np.random.default_rng(0))
    device = em.DeviceEmulator(plant, Calibration(), rate_hz=1000)
    # The sleep ends 150 us before the instant (spin_us) and oversleeps: sample 5 goes out
    # 350 us late, 9 600 us, 14 2.85 ms (the loop held up: 15 starts 1.85 ms late, 16 0.85 ms;
    # 17 is on time again).
    clock = DrivenClock(device, {5: 500_000, 9: 750_000, 14: 3_000_000})
    link = str(tmp_path / 'rig')
    out = em.run(device, link, duration=0.03, spin_us=150, clock=clock.clock, sleep=clock.sleep)
    assert not os.path.exists(link)             # removed when it stops
    assert out['samples'] == 30
    assert out['sent_late_quarter'] == 5        # 5, 9, 14, 15, 16
    assert out['sent_late_half'] == 4           # 9, 14, 15, 16
    assert 2850 <= out['send_slip_max_us'] <= 2870
    assert out['late_ticks'] == 1               # 15: its wait began more than a period late
    assert out['dropped_frames'] == 0


def test_an_emulator_on_time_counts_no_lateness(tmp_path):
    plant = TrmsPlant(PlantConfig.from_mapping({'counts_per_turn': 0}), np.random.default_rng(0))
    device = em.DeviceEmulator(plant, Calibration(), rate_hz=500)
    clock = DrivenClock(device, {})
    out = em.run(device, str(tmp_path / 'rig'), duration=0.02, clock=clock.clock,
                 sleep=clock.sleep)
    assert out['samples'] == 10
    assert (out['sent_late_quarter'], out['sent_late_half'], out['late_ticks']) == (0, 0, 0)
    assert 1 <= out['send_slip_max_us'] < 250      # the worst slip, however small (1 us a look)
