"""Open-loop voltage profiles: each signal's shape, the yaw guard, and the refusals."""
import math

import numpy as np
import pytest

from trms_common.config import ConfigError
from trms_control.excitation import Excitation


def test_steps_hold_each_level_for_their_dwell_and_end():
    e = Excitation({'main': [{'kind': 'steps', 't0': 1.0, 'dwell': 2.0, 'levels': [0.5, -1.0]}]})
    assert [e.voltage(t)[0] for t in (0.5, 1.0, 2.9, 3.0, 4.9, 5.0)] == [0, 0.5, 0.5, -1, -1, 0]
    assert e.end() == 5.0


def test_a_multisine_peaks_at_its_amplitude_and_a_prbs_is_two_levels():
    e = Excitation({'main': [{'kind': 'multisine', 't0': 0.0, 't1': 50.0, 'amplitude': 0.8,
                              'f_min': 0.1, 'f_max': 2.0, 'components': 8}],
                    'tail': [{'kind': 'prbs', 't0': 0.0, 't1': 50.0, 'amplitude': 0.4,
                              'offset': 0.1, 'bit': 0.5, 'seed': 2}]})
    u = np.array([e.voltage(t) for t in np.arange(0.0, 50.0, 1e-3)])
    assert abs(np.abs(u[:, 0]).max() - 0.8) < 1e-3
    assert sorted(set(np.round(u[:, 1], 12))) == [-0.3, 0.5]
    # a new sign at most every bit: runs of whole bits
    flips = np.flatnonzero(np.diff(u[:, 1]))
    assert (np.diff(flips) % 500 == 0).all()


def test_a_chirp_sweeps_between_its_frequencies():
    e = Excitation({'main': [{'kind': 'chirp', 't0': 0.0, 't1': 20.0, 'amplitude': 1.0,
                              'f0': 0.1, 'f1': 1.0}]})
    t = np.arange(0.0, 20.0, 1e-3)
    u = np.array([e.voltage(x)[0] for x in t])
    zeros = t[1:][np.diff(np.sign(u)) != 0]
    early, late = np.diff(zeros[:3]).mean(), np.diff(zeros[-3:]).mean()
    assert late < early / 4           # half periods shrink as the frequency rises


def test_the_guard_pushes_the_yaw_back_and_is_clamped():
    e = Excitation({'tail': [{'kind': 'hold', 'value': 0.0}],
                    'guard': {'yaw': {'kp': 2.0, 'kd': 0.0, 'limit': 0.5}}})
    assert e.voltage(0.0, (0.0, 1.0)) == (0.0, 0.0)        # phi_0: the first measured yaw
    assert e.voltage(0.001, (0.0, 1.1))[1] == pytest.approx(-0.2)
    assert e.voltage(0.002, (0.0, 2.0))[1] == -0.5
    e.reset()
    assert e.voltage(0.0, (0.0, 2.0))[1] == 0.0
    d = Excitation({'guard': {'yaw': {'kp': 0.0, 'kd': 1.0, 'limit': 5.0}}})
    u = [d.voltage(k * 1e-3, (0.0, 0.5 * k * 1e-3))[1] for k in range(2000)]
    assert u[-1] == pytest.approx(-0.5, rel=1e-3)          # -kd times the filtered rate


def test_breakpoints_still_work_and_bad_profiles_are_refused():
    e = Excitation([[0.0, 1.0, 0.0], [2.0, 1.5, -0.5]])
    assert e.voltage(1.0) == (1.0, 0.0) and e.voltage(2.5) == (1.5, -0.5)
    for bad, what in (({'main': [{'kind': 'square'}]}, 'kind'),
                      ({'main': [{'kind': 'steps', 'levels': [], 'dwell': 1}]}, 'levels'),
                      ({'main': [{'kind': 'chirp', 'amplitude': 1, 'f0': 0, 'f1': 1}]}, 't1'),
                      ({'mains': []}, 'mains'),
                      ([[1.0, 0.0, 0.0], [0.5, 0.0, 0.0]], 'decrease')):
        with pytest.raises(ConfigError, match=what):
            Excitation(bad)
    assert not math.isfinite(Excitation({'main': [{'kind': 'hold', 'value': 1}]}).signals[0][0].t1)
