"""Plant core: equilibria, energy, integration accuracy, determinism, limits, configuration."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from trms_plant.disturbances import DisturbanceSchedule, parse_disturbances
from trms_plant.model import TrmsPlant, derivatives, make_rhs
from trms_common.config import ConfigError
from trms_plant.params import PlantConfig, load_parameter_set


def plant(**kw):
    kw.setdefault('counts_per_turn', 0)
    seed = kw.pop('seed', 0)
    return TrmsPlant(PlantConfig.from_mapping(kw), np.random.default_rng(seed))


def run(p, u1, u2, seconds, dt=1e-3):
    n = int(round(seconds / dt))
    for k in range(n):
        p.step(k * dt, dt, u1, u2)
    return np.array(p.x)


def test_parameter_sets_load_as_printed():
    s = load_parameter_set('seed')
    assert (s.I1, s.I2, s.a1, s.b2, s.Mg, s.K2, s.T11, s.Kc) == (
        0.067, 0.021, 0.0, 0.092, 0.5, 2.0, 2.0, -0.5)
    f = load_parameter_set('feedback_33_949')
    assert (f.I1, f.a1, f.Mg, f.B1phi, f.K2, f.T0, f.Kc) == (0.068, 0.0135, 0.32, 0.1, 0.8, 3.5,
                                                             -0.2)


@pytest.mark.parametrize('fidelity', ['seed', 'full'])
def test_rest_stays_at_rest(fidelity):
    p = plant(fidelity=fidelity)
    x = run(p, 0.0, 0.0, 2.0)
    assert_allclose(x, np.zeros(7), atol=0.0)


@pytest.mark.parametrize('u1', [0.5, 1.0, 2.0])
def test_pitch_settles_at_analytic_equilibrium(u1):
    # Yaw locked, seed fidelity: b1 tau1 + a1 tau1|tau1| = Mg sin(psi), tau1 = K1 u1 / T10.
    # The pitch pendulum is very lightly damped (zeta ~ 0.002), so integrate long at 10 ms.
    p = plant(locked='yaw', pitch_stops=[-1.5, 1.5])
    x = run(p, u1, 0.0, 2500.0, dt=0.01)
    prm = p.params
    tau1 = prm.K1 * u1 / prm.T10
    psi = math.asin((prm.b1 * tau1 + prm.a1 * tau1 * abs(tau1)) / prm.Mg)
    assert abs(x[0] - psi) < 1e-4
    assert abs(x[4] - tau1) < 1e-9
    assert x[2] == 0.0 and x[3] == 0.0


@pytest.mark.parametrize('fidelity', ['seed', 'full'])
@pytest.mark.parametrize('psi0', [0.3, 0.8, -0.6])
def test_free_swing_energy_never_increases(fidelity, psi0):
    p = plant(fidelity=fidelity, initial_state=[psi0, 0, 0, 0, 0, 0, 0])
    prm = p.params
    energies = []
    dt = 1e-3
    for k in range(15000):
        psi, dpsi = p.x[0], p.x[1]
        energies.append(0.5 * prm.I1 * dpsi ** 2 + prm.Mg * (1.0 - math.cos(psi)))
        p.step(k * dt, dt, 0.0, 0.0)
    e = np.array(energies)
    assert np.max(np.diff(e)) <= 1e-12 * e[0]
    assert e[-1] < 0.999 * e[0]  # and friction really dissipates


def test_full_fidelity_coulomb_friction_stops_a_small_swing_sooner():
    seed = plant(fidelity='seed', initial_state=[0.05, 0, 0, 0, 0, 0, 0])
    full = plant(fidelity='full', initial_state=[0.05, 0, 0, 0, 0, 0, 0])
    xs, xf = run(seed, 0, 0, 20.0), run(full, 0, 0, 20.0)
    assert abs(xf[1]) < 0.2 * abs(xs[1]) or abs(xf[0]) < 0.2 * abs(xs[0])


def test_rk4_matches_solve_ivp_on_piecewise_constant_voltages():
    # Wide stops: the reference ODE has none, and stops are tested on their own.
    cfg = PlantConfig.from_mapping({'counts_per_turn': 0, 'pitch_stops': [-3, 3],
                                    'yaw_stops': [-100, 100]})
    p = TrmsPlant(cfg)
    profile = [(0.0, 1.5, 0.8), (1.0, -0.5, 1.6), (2.2, 2.0, -1.0), (3.5, 0.3, 0.4)]
    dt, T = 1e-3, 5.0
    n = int(round(T / dt))

    def u_at(t):
        u = profile[0][1:]
        for t0, a, b in profile:
            if t >= t0 - 1e-12:
                u = (a, b)
        return u

    traj = [np.array(p.x)]
    for k in range(n):
        u = u_at(k * dt)
        p.step(k * dt, dt, *u)
        traj.append(np.array(p.x))
    traj = np.array(traj)

    x = np.zeros(7)
    bounds = [t0 for t0, _, _ in profile] + [T]
    ref_t, ref_x = [], []
    for (t0, a, b), t1 in zip(profile, bounds[1:]):
        grid = np.arange(int(round(t0 / dt)), int(round(t1 / dt)) + 1) * dt
        sol = solve_ivp(lambda t, y: derivatives(t, y, (a, b), cfg.params), (t0, t1), x,
                        method='DOP853', rtol=1e-10, atol=1e-12, t_eval=grid)
        ref_t.append(sol.t[:-1])
        ref_x.append(sol.y[:, :-1].T)
        x = sol.y[:, -1]
    ref_x = np.vstack(ref_x + [x[None, :]])
    err = np.max(np.abs(traj[:, [0, 2]] - ref_x[:, [0, 2]]))
    assert p.stop_hits == 0
    assert err < 1e-6
    assert np.max(np.abs(traj[:, 0])) > 0.05  # the profile really moved the beam


def test_same_seed_same_trajectory_different_seed_different_noise():
    def trajectory(seed):
        p = plant(seed=seed, noise_std=1e-3, counts_per_turn=4096, fidelity='full',
                  disturbances=[{'channel': 'd2a', 'kind': 'gust', 'amplitude': 0.5,
                                 'frequency': 2.0}])
        ys = []
        for k in range(2000):
            ys.append(p.measure())
            p.step(k * 1e-3, 1e-3, 1.0, 0.5)
        return np.array(ys), np.array(p.x)

    (ya, xa), (yb, xb), (yc, xc) = trajectory(7), trajectory(7), trajectory(8)
    assert np.array_equal(ya, yb) and np.array_equal(xa, xb)
    assert not np.array_equal(ya, yc)
    assert not np.array_equal(xa, xc)


def test_reset_restores_initial_state_and_generator():
    p = plant(noise_std=1e-3, seed=3)
    first = [p.measure() for _ in range(5)]
    run(p, 1.0, 1.0, 0.5)
    p.reset(rng=np.random.default_rng(3))
    assert p.x == tuple([0.0] * 7)
    assert [p.measure() for _ in range(5)] == first


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_voltage_never_reaches_dynamics(bad):
    a, b = plant(), plant()
    run(a, bad, bad, 0.5)
    run(b, 0.0, 0.0, 0.5)
    assert a.x == b.x


def test_voltage_is_clamped_inside_the_core():
    a, b = plant(u_max=2.5), plant(u_max=2.5)
    run(a, 100.0, -100.0, 1.0)
    run(b, 2.5, -2.5, 1.0)
    assert a.x == b.x


def test_quantization_to_encoder_counts():
    p = plant(counts_per_turn=4096, initial_state=[0.1234567, 0, -0.7654321, 0, 0, 0, 0])
    q = 2 * math.pi / 4096
    psi, phi = p.measure()
    assert abs(psi / q - round(psi / q)) < 1e-9 and abs(psi - 0.1234567) <= q / 2
    assert abs(phi / q - round(phi / q)) < 1e-9 and abs(phi + 0.7654321) <= q / 2


def test_mechanical_stop_holds_angle_and_kills_rate_into_it():
    p = plant(pitch_stops=[-0.3, 0.3], locked='yaw')
    run(p, 2.5, 0.0, 10.0)
    assert p.x[0] == pytest.approx(0.3) and p.x[1] <= 0.0
    assert p.stop_hits > 0


def test_pitch_lock_holds_pitch():
    p = plant(locked='pitch', initial_state=[0.2, 0, 0, 0, 0, 0, 0])
    x = run(p, 2.0, 1.0, 3.0)
    assert x[0] == 0.2 and x[1] == 0.0
    assert abs(x[2]) > 0.01  # yaw still moves


def test_full_fidelity_cross_reaction_is_a_lag_of_tau1():
    p = plant(fidelity='full', locked='pitch')
    prm = p.params
    x = run(p, 1.0, 0.0, 40.0)
    tau1 = prm.K1 / prm.T10
    assert x[6] == pytest.approx(prm.Kc * tau1, rel=1e-6)  # static gain Kc
    s = plant(fidelity='seed', locked='pitch')
    xs = run(s, 1.0, 0.0, 1.0)
    assert xs[6] == pytest.approx(1.75 * prm.Kc * prm.b1 * xs[4], rel=1e-12)


def test_disturbance_kinds_on_their_channels():
    ds = parse_disturbances([
        {'channel': 'd2a', 'kind': 'impulse', 'amplitude': 0.5, 't0': 1.0},
        {'channel': 'd3a', 'kind': 'step', 'amplitude': 0.2, 't0': 2.0},
        {'channel': 'd2b', 'kind': 'pulse', 'amplitude': -1.0, 't0': 3.0, 'width': 0.5},
        {'channel': 'd3b', 'kind': 'sine', 'amplitude': 2.0, 'frequency': 1.0, 't0': 0.0},
    ])
    sched = DisturbanceSchedule(ds)
    rng = np.random.default_rng(0)
    dt = 1e-3
    vals = np.array([sched.evaluate(k * dt, dt, rng) for k in range(5000)])
    assert vals[:, 0].sum() * dt == pytest.approx(0.5)  # impulse area
    assert np.count_nonzero(vals[:, 0]) == 1 and vals[1000, 0] != 0
    assert vals[1999, 1] == 0 and vals[2000, 1] == 0.2 and vals[4999, 1] == 0.2
    assert np.count_nonzero(vals[:, 2]) == 500 and vals[3000, 2] == -1.0
    assert vals[250, 3] == pytest.approx(2.0)


@pytest.mark.parametrize('dt', [1e-3, 4e-3])
def test_a_schedule_skips_only_steps_where_nothing_acts(dt):
    """The schedule answers zeros outside [first start, last end] without looking at its
    disturbances: every step equals the disturbances' own rules, at instants on and between
    the steps' edges, and a gust draws the same numbers (it draws only while active)."""
    ds = parse_disturbances([
        {'channel': 'd2a', 'kind': 'impulse', 'amplitude': 0.5, 't0': 0.5005},   # first
        {'channel': 'd3a', 'kind': 'impulse', 'amplitude': 0.5, 't0': 2.5025},   # last
        {'channel': 'd2b', 'kind': 'pulse', 'amplitude': -1.0, 't0': 1.5, 'width': 0.5},
        {'channel': 'd3b', 'kind': 'gust', 'amplitude': 0.2, 'frequency': 2.0, 't0': 1.2,
         't1': 2.2},
        {'channel': 'd3b', 'kind': 'sine', 'amplitude': 0.3, 'frequency': 1.0, 't0': 0.7,
         't1': 2.3},
    ])
    fast, full = DisturbanceSchedule(ds), DisturbanceSchedule(ds)
    full._first, full._last = -math.inf, math.inf           # looks at every step
    rng_fast, rng_full = np.random.default_rng(4), np.random.default_rng(4)
    steps = int(round(3.0 / dt))
    a = np.array([fast.evaluate(k * dt, dt, rng_fast) for k in range(steps)])
    b = np.array([full.evaluate(k * dt, dt, rng_full) for k in range(steps)])
    assert np.array_equal(a, b)
    assert np.count_nonzero(a[:, 0]) == 1 and np.count_nonzero(a[:, 1]) == 1
    assert a[:, 0].sum() * dt == pytest.approx(0.5) and a[:, 1].sum() * dt == pytest.approx(0.5)
    assert np.all(a[: int(0.49 / dt)] == 0.0) and np.all(a[int(2.51 / dt):] == 0.0)
    assert rng_fast.standard_normal() == rng_full.standard_normal()


def test_gust_is_band_limited_with_the_asked_deviation():
    ds = parse_disturbances([{'channel': 'd2b', 'kind': 'gust', 'amplitude': 0.3,
                              'frequency': 1.0}])
    sched = DisturbanceSchedule(ds)
    rng = np.random.default_rng(1)
    g = np.array([sched.evaluate(k * 1e-3, 1e-3, rng)[2] for k in range(200000)])
    assert np.std(g) == pytest.approx(0.3, rel=0.15)
    spec = np.abs(np.fft.rfft(g)) ** 2
    f = np.fft.rfftfreq(g.size, 1e-3)
    assert spec[f > 50].mean() < 1e-3 * spec[(f > 0) & (f < 0.5)].mean()


def test_disturbance_on_matched_channel_moves_the_rotor_state():
    p = plant(locked='yaw', disturbances=[{'channel': 'd3a', 'kind': 'step', 'amplitude': 0.5}])
    x = run(p, 0.0, 0.0, 30.0)  # 15 rotor time constants T11/T10
    assert x[4] == pytest.approx(0.5 * p.params.T11 / p.params.T10, rel=1e-6)


def test_perturbation_scales_named_parameters():
    p = plant(perturbation={'I1': 0.1, 'Kc': -0.5})
    base = load_parameter_set('seed')
    assert p.params.I1 == pytest.approx(base.I1 * 1.1)
    assert p.params.Kc == pytest.approx(base.Kc * 0.5)
    r = plant(perturbation_random=0.2, seed=5)
    ratio = [getattr(r.params, n) / getattr(base, n) for n in ('I1', 'I2', 'Mg', 'K1')]
    assert all(0.8 <= v <= 1.2 for v in ratio) and len(set(ratio)) == 4


def test_rhs_matches_the_design_equations_at_a_random_state():
    prm = load_parameter_set('feedback_33_949')
    rng = np.random.default_rng(11)
    x = rng.uniform(-1, 1, 7)
    u = (0.7, -1.3)
    dx = make_rhs(prm, 'full', 'none', 1e-3)(tuple(x), *u, (0.0,) * 4)
    psi, dpsi, phi, dphi, t1, t2, mr = x
    m1 = prm.a1 * t1 * abs(t1) + prm.b1 * t1
    m2 = prm.a2 * t2 * abs(t2) + prm.b2 * t2
    ddpsi = (m1 - prm.Mg * math.sin(psi) - prm.B1psi * dpsi
             - prm.B2psi * math.tanh(dpsi / 1e-3) - prm.Kgy * m1 * dphi * math.cos(psi)
             + prm.H / 2 * math.sin(2 * psi) * dphi ** 2) / prm.I1
    ddphi = (m2 - prm.B1phi * dphi - prm.B2phi * math.tanh(dphi / 1e-3) - mr) / prm.I2
    dt1 = (prm.K1 * u[0] - prm.T10 * t1) / prm.T11
    dt2 = (prm.K2 * u[1] - prm.T20 * t2) / prm.T21
    dmr = (prm.Kc * (prm.T0 * dt1 + t1) - mr) / prm.Tp
    assert_allclose(dx, [dpsi, ddpsi, dphi, ddphi, dt1, dt2, dmr], rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize('data, match', [
    ({'fidelity': 'exact'}, 'plant.fidelity'),
    ({'parameter_set': 'nope'}, 'unknown set'),
    ({'u_max': -1}, 'plant.u_max'),
    ({'u_max': 'big'}, 'expected a number'),
    ({'pitch_stops': [1, -1]}, 'low must be below high'),
    ({'locked': 'both'}, 'plant.locked'),
    ({'gain': 3}, 'unknown key'),
    ({'disturbances': [{'channel': 'd9', 'kind': 'step', 'amplitude': 1}]}, 'channel'),
    ({'disturbances': [{'channel': 'd2a', 'kind': 'sine', 'amplitude': 1}]}, 'frequency'),
    ({'perturbation': {'I9': 0.1}}, 'unknown key'),
    ({'initial_state': [0, 0]}, 'initial_state'),
])
def test_bad_configuration_is_a_one_line_error(data, match):
    with pytest.raises(ConfigError, match=match) as info:
        PlantConfig.from_mapping(data)
    assert '\n' not in str(info.value)


def test_parameter_set_from_a_file(tmp_path):
    text = (load_parameter_set('seed').as_dict())
    text['name'] = 'mine'
    text['Mg'] = 0.4
    import yaml
    f = tmp_path / 'mine.yaml'
    f.write_text(yaml.safe_dump(text))
    assert load_parameter_set(str(f)).Mg == 0.4
    f.write_text('I1: [1, 2\n')
    with pytest.raises(ConfigError, match='invalid YAML'):
        load_parameter_set(str(f))
