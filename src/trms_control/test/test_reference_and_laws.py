"""Reference generators (derivatives, continuity) and law building blocks."""
import math

import numpy as np
import pytest

from trms_control.laws import (Controller, ControllerConfig, SmoothReaching, TerminalSurface,
                               make_axis)
from trms_control.params import controller_config, load_gain_sets
from trms_control.reference import Reference, controller_reference, filtered_step
from trms_common.config import ConfigError
from trms_plant.model import actuator

SPECS = {
    'step': [{'kind': 'step', 't0': 0.5, 'amplitude': 0.3, 'prefilter': 2.5}],
    'square': [{'kind': 'square', 'amplitude': 0.2, 'offset': 0.1, 'period': 4.0, 't0': 0.2,
                'prefilter': 8.0}],
    'sine': [{'kind': 'sine', 'amplitude': 0.2, 'frequency': 0.3, 'phase': 0.4}],
    'multisine': [{'kind': 'multisine', 'components': [[0.7, 0.1], [0.5, 4.0], [0.2, 3.0]]}],
    'chirp': [{'kind': 'chirp', 'amplitude': 0.1, 'f0': 0.05, 'f1': 0.5, 'sweep': 6.0}],
    'sum': [{'kind': 'hold', 'value': 0.1}, {'kind': 'step', 't0': 1.0, 'amplitude': -0.2}],
}


@pytest.mark.parametrize('name', list(SPECS))
def test_derivatives_are_consistent_with_the_values(name):
    ref = Reference({'pitch': SPECS[name]})
    h = 1e-5
    for t in np.linspace(0.3, 9.0, 37):
        s = [ref.sample(t + d)[0] for d in (-h, 0.0, h)]
        for i in range(3):  # each derivative is the central difference of the one before
            fd = (s[2][i] - s[0][i]) / (2 * h)
            assert fd == pytest.approx(s[1][i + 1], rel=1e-5, abs=1e-6), (t, i)


def test_prefiltered_step_has_continuous_derivatives_up_to_the_third():
    w = 3.0
    # Every derivative up to the third tends to 0 as tau -> 0+ (the fourth jumps to w^4).
    for tau in (1e-3, 1e-6, 1e-9):
        assert np.allclose(filtered_step(tau, w), 0.0, atol=2 * w ** 4 * tau)
    assert filtered_step(-1e-9, w) == (0.0, 0.0, 0.0, 0.0)
    assert filtered_step(100.0, w)[0] == pytest.approx(1.0)
    ys = [filtered_step(t, w)[0] for t in np.linspace(0, 10, 2001)]
    assert max(ys) <= 1.0 + 1e-15  # no overshoot
    settle = next(t for t in np.linspace(0, 10, 100001) if filtered_step(t, w)[0] >= 0.98)
    assert settle == pytest.approx(9.08 / w, rel=0.01)


def test_square_levels_and_the_paper_multisine():
    ref = Reference({'pitch': SPECS['square'],
                     'yaw': [{'kind': 'multisine', 'components': [[1.0, 1.0], [0.3, 0.4],
                                                                  [0.55, 0.4]]}]})
    assert ref.sample(0.0)[0][0] == pytest.approx(0.1)
    assert ref.sample(2.1)[0][0] == pytest.approx(0.3, abs=1e-3)     # offset + amplitude
    assert ref.sample(4.1)[0][0] == pytest.approx(-0.1, abs=1e-3)    # offset - amplitude
    assert ref.sample(402.1)[0][0] == pytest.approx(0.3, abs=1e-3)   # long runs stay exact
    t = 2.0
    assert ref.sample(t)[1][0] == pytest.approx(math.sin(t) + 0.85 * math.sin(0.4 * t))


def test_controller_reference_takes_the_third_derivative_from_two_samples():
    ref = Reference({'pitch': SPECS['sine'], 'yaw': SPECS['step']})
    dt = 1e-3
    r = controller_reference(ref.sample(2.0), ref.sample(2.0 + dt), dt)
    exact = ref.sample(2.0 + dt / 2)
    assert r[0][3] == pytest.approx(exact[0][3], rel=1e-5)
    assert r[1][3] == pytest.approx(exact[1][3], rel=1e-5)


@pytest.mark.parametrize('spec, match', [
    ({'pitch': [{'kind': 'ramp'}]}, 'kind'),
    ({'pitch': [{'kind': 'step', 'amplitude': 0.1, 'prefilter': 0}]}, 'prefilter'),
    ({'pitch': [{'kind': 'sine', 'amplitude': 0.1}]}, 'frequency'),
    ({'roll': []}, 'unknown key'),
])
def test_bad_reference_is_refused(spec, match):
    with pytest.raises(ConfigError, match=match):
        Reference(spec)


def test_terminal_surface_is_c1_and_nonsingular():
    sf = TerminalSurface(4.0, 4.0, 1.0, 0.6, 0.01)
    lo, hi = sf.terminal(0.01 - 1e-10), sf.terminal(0.01 + 1e-10)
    assert lo[0] == pytest.approx(hi[0], rel=1e-6) and lo[1] == pytest.approx(hi[1], rel=1e-6)
    assert sf.terminal(-0.3)[0] == pytest.approx(-(0.3 ** 0.6))
    slopes = [sf.terminal(e)[1] for e in np.linspace(-0.02, 0.02, 4001)]
    assert max(slopes) < 10.0  # bounded, where gamma |e|^(gamma - 1) is not


@pytest.mark.parametrize('phi', [0.0, 0.1])
def test_smooth_reaching_inverse(phi):
    r = SmoothReaching(0.5, 3.0, phi)
    for s in (-2.0, -0.05, 0.03, 1.0):
        assert r.inverse(r.value(s)) == pytest.approx(s)


def test_gain_sets_load_from_config_and_every_law_builds():
    gains = load_gain_sets()
    assert set(gains) == {'smc', 'ismc', 'tsmc', 'sta'}
    for law, axes in gains.items():
        for a, g in axes.items():
            make_axis(law, g, f'{law}.{a}')


@pytest.mark.parametrize('override, match', [
    ({'ismc': {'pitch': {'eta': -1.0}}}, 'eta'),
    ({'ismc': {'pitch': {'a0': 100.0}}}, 'a2\\*a1'),
    ({'tsmc': {'yaw': {'gamma': 1.5}}}, 'gamma'),
    ({'smc': {'pitch': {'kk': 1.0}}}, 'unknown key'),
    ({'smc': {'pitch': {'c0': 40.0}}}, 'c2\\*c1 must exceed c0'),
    ({'tsmc': {'yaw': {'c0': 17.0}}}, 'c2\\*c1 must exceed c0'),
])
def test_invalid_gains_are_refused_with_a_reason(override, match):
    with pytest.raises(ConfigError, match=match):
        controller_config({'law': 'ismc', 'gains': override})


def test_refused_switch_leaves_the_law_and_its_state_unchanged():
    cfg = controller_config({'law': 'ismc'})
    c = Controller(cfg)
    x = (0.05, 0.0, 0.1, 0.0, 0.5, 0.2, 0.0)
    ref = ((0.1, 0, 0, 0), (0.2, 0, 0, 0))
    u = c.update(0.0, 1e-3, x, ref)
    for bad in ('lqr', 'tsmc'):
        gains = {'pitch': {'c1': -1}} if bad == 'tsmc' else None
        with pytest.raises(ConfigError):
            c.switch(bad, x, ref, gains=gains)
        assert c.law == 'ismc' and c.config.law == 'ismc'
    assert c.update(1e-3, 1e-3, x, ref) == pytest.approx(u, abs=1e-2)
    assert isinstance(cfg, ControllerConfig)


def test_output_is_always_clamped():
    for law in ('smc', 'ismc', 'sta'):
        c = Controller(controller_config({'law': law}))
        u = c.update(0.0, 1e-3, (0.0,) * 7, ((5.0, 0, 0, 500.0), (-9.0, 0, 0, -500.0)))
        assert u == (2.5, -2.5)


def test_a_refused_law_is_refused_with_its_reason():
    with pytest.raises(ConfigError, match='pid is not offered: a model-free PID cannot meet'):
        controller_config({'law': 'pid'})
    c = Controller(controller_config({'law': 'ismc'}))
    with pytest.raises(ConfigError, match='not offered'):
        c.switch('pid', (0.0,) * 7, ((0.0,) * 4, (0.0,) * 4), gains={})
    assert c.law == 'ismc'


@pytest.mark.parametrize('pure', [False, True])
def test_the_output_compensates_the_rig_s_actuator_and_the_law_works_on_the_motor_voltage(
        pure, monkeypatch):
    """With a dead zone and an offset configured, the command is the applied voltage that
    gives the motors what the uncompensated law gives (compiled period and Python alike)."""
    if pure:
        monkeypatch.setattr(Controller, '_compiled_law', lambda self: None)
    # near case 4.3's settled state (seed model): neither rotor at its clamp
    x = (0.1979, 0.003, 0.4948, 0.0076, 1.0896, -0.7511, -0.0858)
    ref = ((0.1979, 0.003, -0.0042, 0.0056), (0.4948, 0.0076, -0.0106, 0.0139))
    act = {'dead_zone': [0.15, 0.1], 'voltage_offset': [0.04, -0.03]}
    plain = Controller(controller_config({'law': 'ismc'}))
    comp = Controller(controller_config({'law': 'ismc', **act}))
    for k in range(50):
        u = plain.update(k * 1e-3, 1e-3, x, ref)
        c = comp.update(k * 1e-3, 1e-3, x, ref)
        assert comp.u == u                       # the law's own output, states alike
        for i in (0, 1):
            assert actuator(c[i], act['voltage_offset'][i], act['dead_zone'][i]) == \
                pytest.approx(u[i], abs=1e-12)
    assert c != u
    comp.config.u_max = 1.0                     # and the command stays within the clamp
    assert max(map(abs, comp.update(0.05, 1e-3, x, ref))) == 1.0
