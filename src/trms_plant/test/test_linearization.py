"""The controller's model inversion against a symbolic derivation from the model equations."""
import numpy as np
import pytest
import sympy as sp

from trms_plant.linearization import output_derivatives
from trms_plant.model import make_rhs
from trms_plant.params import load_parameter_set


def symbolic_third_derivatives(p, fidelity, coupling):
    """y''' = F + G u by sympy, from the docs/plant.md equations (no Coulomb friction)."""
    names = 'psi dpsi phi dphi t1 t2 mr u1 u2'
    psi, dpsi, phi, dphi, t1, t2, mr, u1, u2 = sp.symbols(names, real=True)
    # Evaluated where tau > 0, so tau|tau| = tau^2 and the derivative is smooth.
    m1 = p.a1 * t1 ** 2 + p.b1 * t1
    m2 = p.a2 * t2 ** 2 + p.b2 * t2
    dt1 = (p.K1 * u1 - p.T10 * t1) / p.T11
    dt2 = (p.K2 * u2 - p.T20 * t2) / p.T21
    kgy, h = (p.Kgy, p.H) if coupling else (0, 0)
    ddpsi = (m1 - p.Mg * sp.sin(psi) - p.B1psi * dpsi - kgy * m1 * dphi * sp.cos(psi)
             + h / 2 * sp.sin(2 * psi) * dphi ** 2) / p.I1
    if not coupling:
        mr_expr, dmr = 0, 0
    elif fidelity == 'seed':
        mr_expr, dmr = 1.75 * p.Kc * m1, 0
    else:
        mr_expr, dmr = mr, (p.Kc * (p.T0 * dt1 + t1) - mr) / p.Tp
    ddphi = (m2 - p.B1phi * dphi - mr_expr) / p.I2
    state = [psi, dpsi, phi, dphi, t1, t2, mr]
    xdot = [dpsi, ddpsi, dphi, ddphi, dt1, dt2, dmr]
    y1ddd = sum(sp.diff(ddpsi, s) * f for s, f in zip(state, xdot))
    y2ddd = sum(sp.diff(ddphi, s) * f for s, f in zip(state, xdot))
    out = {}
    for name, e in (('1', sp.expand(y1ddd)), ('2', sp.expand(y2ddd))):
        out['g' + name + '1'] = sp.diff(e, u1)
        out['g' + name + '2'] = sp.diff(e, u2)
        out['F' + name] = e.subs({u1: 0, u2: 0})
    out['y1dd'], out['y2dd'] = ddpsi, ddphi
    return {k: sp.lambdify(state, v, 'math') for k, v in out.items()}


@pytest.mark.parametrize('set_name', ['seed', 'feedback_33_949'])
@pytest.mark.parametrize('fidelity', ['seed', 'full'])
@pytest.mark.parametrize('coupling', [True, False])
def test_drift_and_input_gains_match_sympy(set_name, fidelity, coupling):
    p = load_parameter_set(set_name)
    sym = symbolic_third_derivatives(p, fidelity, coupling)
    rng = np.random.default_rng(42)
    for _ in range(25):
        x = rng.uniform([-1, -2, -3, -2, 0.05, 0.05, -0.5], [1, 2, 3, 2, 2, 2, 0.5])
        y1dd, y2dd, F1, F2, g11, g21, g22 = output_derivatives(tuple(x), p, fidelity, coupling)
        args = list(x)
        assert sym['g12'](*args) == 0
        assert g11 == pytest.approx(sym['g11'](*args), rel=1e-10, abs=1e-12)
        assert g21 == pytest.approx(sym['g21'](*args), rel=1e-10, abs=1e-12)
        assert g22 == pytest.approx(sym['g22'](*args), rel=1e-10, abs=1e-12)
        assert F1 == pytest.approx(sym['F1'](*args), rel=1e-9, abs=1e-10)
        assert F2 == pytest.approx(sym['F2'](*args), rel=1e-9, abs=1e-10)
        assert y1dd == pytest.approx(sym['y1dd'](*args), rel=1e-12, abs=1e-12)
        assert y2dd == pytest.approx(sym['y2dd'](*args), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize('fidelity', ['seed', 'full'])
def test_second_derivatives_are_the_plant_accelerations(fidelity):
    """With coupling, y'' is exactly the plant's acceleration (Coulomb friction removed)."""
    from dataclasses import replace
    p = replace(load_parameter_set('seed'), B2psi=0.0, B2phi=0.0)
    rhs = make_rhs(p, fidelity, 'none', 1e-3)
    rng = np.random.default_rng(1)
    for _ in range(10):
        x = tuple(rng.uniform(-1, 1, 7))
        dx = rhs(x, 0.3, -0.2, (0.0,) * 4)
        y1dd, y2dd = output_derivatives(x, p, fidelity, True)[:2]
        assert y1dd == pytest.approx(dx[1], rel=1e-12)
        assert y2dd == pytest.approx(dx[3], rel=1e-12)


def test_pitch_gain_is_the_design_expression_and_never_singular():
    p = load_parameter_set('feedback_33_949')
    for tau1 in (-2.0, -0.1, 0.0, 0.5, 2.0):
        g11 = output_derivatives((0, 0, 0, 0, tau1, 0, 0), p, 'seed', False)[4]
        assert g11 == pytest.approx((2 * p.a1 * abs(tau1) + p.b1) * p.K1 / (p.I1 * p.T11))
        assert g11 > 0
    # Even at an absurd yaw rate the gyroscopic factor is floored, so g11 stays positive.
    assert output_derivatives((0, 0, 0, 100.0, 1.0, 0, 0), p, 'seed', True)[4] > 0


def test_the_models_helpers_are_its_right_hand_side():
    from trms_plant.dynamics import (CROSS_REACTION_STATIC, cross_reaction_rate, rotor_lag_step,
                                     rotor_rates, static_cross_reaction, thrust)
    from trms_plant.model import rk4_step
    p = load_parameter_set('seed')
    x = (0.1, 0.2, -0.3, 0.4, 0.6, -0.5, 0.01)
    full = make_rhs(p, 'full')(x, 1.2, -0.7, (0.0,) * 4)
    assert rotor_rates(p, x[4], x[5], 1.2, -0.7) == pytest.approx(full[4:6], rel=1e-15)
    assert cross_reaction_rate(p, x[4], full[4], x[6]) == pytest.approx(full[6], rel=1e-15)
    seed = make_rhs(p, 'seed')(x, 0.0, 0.0, (0.0,) * 4)
    m2 = thrust(x[5], p.a2, p.b2)
    assert seed[3] == pytest.approx((m2 - p.B1phi * x[3] - static_cross_reaction(p, x[4]))
                                    / p.I2, rel=1e-12)
    assert static_cross_reaction(p, x[4]) == CROSS_REACTION_STATIC * p.Kc * thrust(
        x[4], p.a1, p.b1)
    # the exact rotor step against fine RK4 of the same equations
    tau = (x[4], x[5])
    h, n = 1e-3, 100
    xs = x
    for _ in range(n):
        xs = rk4_step(make_rhs(p, 'seed'), xs, 1.2, -0.7, (0.0,) * 4, h / n)
    assert rotor_lag_step(p, *tau, 1.2, -0.7, h) == pytest.approx(xs[4:6], rel=1e-10)
