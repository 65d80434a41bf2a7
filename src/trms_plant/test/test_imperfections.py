"""A rig's imperfections in the plant core: dead zone, voltage offset, delay, encoder zero."""
import numpy as np
import pytest

from trms_common.config import ConfigError
from trms_plant.model import TrmsPlant, actuator, actuator_inverse
from trms_plant.params import PlantConfig


def plant(**keys):
    spec = dict(parameter_set='feedback_33_949', locked='yaw', counts_per_turn=0)
    spec.update(keys)
    return TrmsPlant(PlantConfig.from_mapping(spec), np.random.default_rng(0))


def rotor_after(p, u1, steps=200):
    for k in range(steps):
        p.step(k * 1e-3, 1e-3, u1, 0.0)
    return p.x[4]


def test_the_actuator_drives_only_the_excess_over_the_dead_zone_after_the_offset():
    assert actuator(0.15, 0.0, 0.2) == 0.0
    assert actuator(0.5, 0.0, 0.2) == pytest.approx(0.3)
    assert actuator(-0.5, 0.0, 0.2) == pytest.approx(-0.3)
    assert actuator(0.5, -0.1, 0.2) == pytest.approx(0.2)
    assert actuator(0.5, 0.05, 0.0) == pytest.approx(0.55)
    assert np.allclose(actuator(np.array([0.1, 1.0]), 0.0, 0.2), [0.0, 0.8])


def test_the_inverse_gives_the_motor_exactly_the_voltage_asked_for():
    v = np.linspace(-2.0, 2.0, 401)
    for offset, dz in ((0.0, 0.0), (0.05, 0.0), (-0.04, 0.15), (0.03, 0.2)):
        u = actuator_inverse(v, offset, dz)
        assert np.allclose(actuator(u, offset, dz), v, atol=1e-15)
        assert all(actuator(actuator_inverse(float(x), offset, dz), offset, dz)
                   == pytest.approx(float(x), abs=1e-15) for x in v[::40])
    assert actuator_inverse(0.0, 0.05, 0.2) == -0.05     # at 0: the offset cancelled


def test_a_voltage_inside_the_dead_zone_moves_nothing_and_the_offset_shifts_it():
    assert rotor_after(plant(dead_zone=[0.2, 0.0]), 0.15) == 0.0
    clean = rotor_after(plant(), 0.3)
    assert rotor_after(plant(dead_zone=[0.2, 0.0]), 0.5) == pytest.approx(clean, rel=1e-12)
    assert rotor_after(plant(voltage_offset=[0.1, 0.0], dead_zone=[0.2, 0.0]), 0.4) == \
        pytest.approx(clean, rel=1e-12)


def test_the_delay_applies_each_voltage_whole_periods_late():
    p, q = plant(input_delay=3), plant()
    xs, ys = [], []
    for k in range(50):
        u = 1.0 if k >= 10 else 0.0
        xs.append(p.step(k * 1e-3, 1e-3, u, 0.0)[4])
        ys.append(q.step(k * 1e-3, 1e-3, u, 0.0)[4])
    assert xs[3:] == ys[:-3] and xs[12] == 0.0 and xs[13] > 0.0
    p.reset()
    assert list(p._pipe) == [(0.0, 0.0)] * 3


def test_the_encoder_reads_the_angle_plus_its_zero_offset():
    p = plant(encoder_offset=[0.02, -0.03], counts_per_turn=4096)
    psi, phi = p.measure()
    q = 2 * np.pi / 4096
    assert abs(psi - 0.02) <= q / 2 and abs(phi + 0.03) <= q / 2
    assert p.x[0] == 0.0


def test_a_negative_dead_zone_is_refused_with_its_name():
    with pytest.raises(ConfigError, match=r'dead_zone\[0\]'):
        PlantConfig.from_mapping({'dead_zone': [-0.1, 0.0]})
