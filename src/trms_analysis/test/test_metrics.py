"""Metrics against signals whose values are known in closed form (within the O(dt) error of the
left-rectangle rule the metrics use)."""
import math

import numpy as np
import pytest

from trms_analysis import metrics as M
from trms_analysis.bag import loop_timing
from trms_analysis.report import axis_metrics

DT = 1e-3
T_END = 20.0
t = np.arange(0.0, T_END, DT)
A, TAU = 0.3, 0.8
e = A * np.exp(-t / TAU)


@pytest.mark.parametrize('fn, exact', [
    (M.ise, A ** 2 * TAU / 2),                      # int A^2 exp(-2t/T) = A^2 T / 2
    (M.iae, A * TAU),                               # int A exp(-t/T) = A T
    (M.itse, A ** 2 * TAU ** 2 / 4),                # int t A^2 exp(-2t/T) = A^2 T^2 / 4
    (M.itae, A * TAU ** 2),                         # int t A exp(-t/T) = A T^2
])
def test_integral_criteria_of_a_decaying_exponential(fn, exact):
    assert fn(t, e) == pytest.approx(exact, rel=2 * DT / TAU)


def test_rms_max_energy_and_mean_of_a_sine():
    u = 2.0 * np.sin(2 * math.pi * 0.5 * t)         # 10 whole periods
    assert M.e_rms(t, u) == pytest.approx(2.0 / math.sqrt(2), rel=1e-3)
    assert M.e_max(u) == pytest.approx(2.0, rel=1e-5)
    assert M.u_energy(t, u) == pytest.approx(4.0 / 2 * T_END, rel=1e-3)
    assert M.u_mean_abs(t, u) == pytest.approx(2.0 * 2 / math.pi, rel=1e-3)


def test_total_variation_and_high_frequency_share():
    # A square wave of amplitude 1 at 5 Hz: 10 jumps of 2 per second.
    sq = np.sign(np.sin(2 * math.pi * 5 * t + 1e-9))
    assert M.chattering_tv(t, sq) == pytest.approx(20.0, rel=1e-2)
    low = np.sin(2 * math.pi * 1.0 * t)
    high = 0.5 * np.sin(2 * math.pi * 100.0 * t)
    share = M.chattering_hf(t, low + high, cutoff_hz=20.0)
    assert share == pytest.approx(0.25 / (1 + 0.25), rel=1e-3)   # energy ratio 0.125 : 0.5


def test_saturation_fraction():
    u = np.concatenate([np.full(300, 2.5), np.zeros(700)])
    assert M.saturation_fraction(u, 2.5) == pytest.approx(0.3)


def test_step_figures_of_a_second_order_response():
    zeta, wn = 0.5, 2.0
    wd = wn * math.sqrt(1 - zeta ** 2)
    phi = math.acos(zeta)
    y = 1 - np.exp(-zeta * wn * t) / math.sqrt(1 - zeta ** 2) * np.sin(wd * t + phi)
    m = M.step_metrics(t, y, 0.0, 0.0, 1.0)
    assert m['overshoot_pct'] == pytest.approx(100 * math.exp(-math.pi * zeta
                                                              / math.sqrt(1 - zeta ** 2)),
                                               rel=1e-3)
    # 2 % settling: the last time the envelope-bounded oscillation leaves the band.
    outside = np.abs(y - 1) > 0.02
    assert m['settling_time'] == pytest.approx(t[np.flatnonzero(outside)[-1] + 1], abs=DT)
    assert 4.0 / (zeta * wn) * 0.8 < m['settling_time'] < 4.0 / (zeta * wn) * 1.2
    # 10-90 % rise of a first-order lag is T ln 9.
    lag = 1 - np.exp(-t / TAU)
    assert M.step_metrics(t, lag, 0.0, 0.0, 1.0)['rise_time'] == pytest.approx(
        TAU * math.log(9), abs=2 * DT)


def test_steady_state_error_and_report_keys():
    yd = np.where(t >= 1.0, 0.5, 0.0)
    y = yd + 0.01
    m = axis_metrics(t, y, yd, np.zeros_like(t))
    assert m['steady_state_error'] == pytest.approx(0.01)
    assert set(m) >= {'ISE', 'IAE', 'settling_time', 'chattering_tv', 'saturation_fraction'}


def test_regulation_from_an_initial_offset_is_a_step_from_the_initial_value():
    """A reference at its final value from the first sample (a step at t = 0, or regulation
    from an offset): settling, rise and overshoot from y(0) to the reference, as stepinfo."""
    y0, r = 0.3, -0.1
    y = r + (y0 - r) * np.exp(-t / TAU)                     # first-order decay to r
    m = axis_metrics(t, y, np.full_like(t, r), np.zeros_like(t))
    assert m['settling_time'] == pytest.approx(TAU * math.log(1 / 0.02), abs=2 * DT)
    assert m['rise_time'] == pytest.approx(TAU * math.log(9), abs=2 * DT)
    assert m['overshoot_pct'] == 0.0
    # underdamped: overshoot beyond r, relative to |r - y0|
    zeta, wn = 0.5, 2.0
    wd = wn * math.sqrt(1 - zeta ** 2)
    s = 1 - np.exp(-zeta * wn * t) / math.sqrt(1 - zeta ** 2) * np.sin(wd * t + math.acos(zeta))
    m = axis_metrics(t, y0 + (r - y0) * s, np.full_like(t, r), np.zeros_like(t))
    assert m['overshoot_pct'] == pytest.approx(
        100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)), rel=1e-3)
    # already at the reference: no step to measure
    m = axis_metrics(t, np.full_like(t, r), np.full_like(t, r), np.zeros_like(t))
    assert math.isnan(m['settling_time']) and math.isnan(m['overshoot_pct'])


def test_loop_latency_starts_at_the_sample_instant_and_lockstep_reports_its_own_figures():
    period, n = 1_000_000, 1000
    stamp = 10**18 + np.arange(n, dtype=np.int64) * period  # sample instants, wall clock
    transport = np.where(np.arange(n) % 10 == 0, 700_000, 100_000)  # to the recorder
    m_log = stamp + transport
    c_log = stamp + 400_000 + np.where(np.arange(n) % 10 == 0, 700_000, 0)
    tm = loop_timing(stamp, m_log, stamp, c_log, period_ns=period)
    assert tm['mode'] == 'realtime'                         # stamps near reception times
    assert tm['latency_p50_us'] == pytest.approx(400.0)     # from the stamp, not m_log
    assert tm['latency_max_us'] == pytest.approx(1100.0)
    assert tm['on_time_fraction'] == pytest.approx(0.9)
    # lockstep: simulated stamps from 0, 2.5 ms of wall time per 1 ms step
    sim = np.arange(n, dtype=np.int64) * period
    wall = 10**18 + np.arange(n, dtype=np.int64) * 2_500_000
    tm = loop_timing(sim, wall, sim, wall + 100_000, deadline_misses=3)
    assert tm['mode'] == 'lockstep' and 'latency_p50_us' not in tm
    assert tm['wall_per_step_p50_us'] == pytest.approx(2500.0)
    assert tm['real_time_factor'] == pytest.approx(0.4)
    assert tm['deadline_misses'] == 3 and tm['gaps'] == 0
    assert 'simulated' in tm['clock']
    # a lockstep bag as recorded: log times are /clock's simulated time, the wall clock is in
    # the publish times; the same figures, and the mode found without the plant's word
    tm2 = loop_timing(sim, sim, sim, sim, m_wall=wall, deadline_misses=3)
    assert tm2 == tm
