"""URED: accuracy on quantized samples (bound derived in docs/estimation.md), uniform
convergence, exactness on ramps, implicit step solving its equation."""
import math

import numpy as np
import pytest

from trms_estimation.ured import Ured, phi1, phi2

H = 1e-3
Q = 2 * math.pi / 4096       # one encoder count
EPS = Q / 2                  # quantization error bound


def accuracy_bound(k1, mu, eps, L, h):
    """|z1 - f'| after convergence: k1 (sqrt(2 eps) + mu (2 eps)^(3/2)) + 2 L h."""
    return k1 * (math.sqrt(2 * eps) + mu * (2 * eps) ** 1.5) + 2 * L * h


@pytest.mark.parametrize('k2, mu', [(2.0, 0.0), (5.0, 2.0), (10.0, 2.0)])
def test_derivative_of_quantized_sine_stays_within_the_derived_bound(k2, mu):
    k1 = 1.5 * math.sqrt(k2)
    u = Ured(k1, k2, mu)
    errors = []
    for k in range(30000):
        t = k * H
        z0, z1 = u.update(round(math.sin(t) / Q) * Q, H)
        if t > 5.0:
            errors.append(z1 - math.cos(t))
    bound = accuracy_bound(k1, mu, EPS, 1.0, H)
    assert np.max(np.abs(errors)) < bound
    assert np.max(np.abs(errors)) > 0.2 * bound   # the bound is not vacuous either


def convergence_time(k1, k2, mu, rate_error, tol):
    u = Ured(k1, k2, mu)
    u.initialize(0.0, 1.0 + rate_error)     # f = sin t: f(0) = 0, f'(0) = 1
    since = None
    for k in range(1, 60000):
        t = k * H
        _, z1 = u.update(round(math.sin(t) / Q) * Q, H)
        if abs(z1 - math.cos(t)) > tol:
            since = None
        elif since is None:
            since = t
    return since


def test_uniform_convergence_from_1_10_and_100_rad_per_s():
    k2, mu = 5.0, 3.0
    k1 = 1.5 * math.sqrt(k2)
    tol = accuracy_bound(k1, mu, EPS, 1.0, H)
    times = [convergence_time(k1, k2, mu, e, tol) for e in (1.0, 10.0, 100.0)]
    assert all(t is not None and t <= 1.0 for t in times), times
    # Without the mu terms the 100 rad/s case is far slower: mu is what makes it uniform.
    slow = convergence_time(k1, k2, 0.0, 100.0, tol)
    assert slow is None or slow > 5.0


@pytest.mark.parametrize('a, b', [(0.3, 0.7), (-1.0, -2.5), (0.0, 12.0)])
def test_no_numerical_chattering_on_a_sampled_ramp(a, b):
    u = Ured(3.35, 5.0, 2.0)
    errs = []
    for k in range(8000):
        _, z1 = u.update(a + b * k * H, H)
        if k > 4000:
            errs.append(z1 - b)
    assert np.max(np.abs(errs)) < 1e-9


def test_explicit_euler_would_chatter_on_the_same_ramp():
    """The reason for the implicit scheme: explicit Euler chatters with amplitude O(h k2)."""
    k1, k2, mu = 3.35, 5.0, 2.0
    z0, z1, errs = 0.3, 0.0, []
    for k in range(8000):
        f = 0.3 + 0.7 * k * H
        s = z0 - f
        z0, z1 = z0 + H * (-k1 * phi1(s, mu) + z1), z1 - H * k2 * phi2(s, mu)
        if k > 4000:
            errs.append(z1 - 0.7)
    assert np.max(np.abs(errs)) > 1e-4


def test_implicit_step_solves_its_equation():
    u = Ured(3.35, 5.0, 2.0)
    u.initialize(0.0, 0.0)
    z0, z1 = u.z0, u.z1
    f = 0.05
    new_z0, new_z1 = u.update(f, H)
    s = new_z0 - f
    # z0+ = z0 + h(-k1 phi1(s) + z1+), z1+ = z1 - h k2 phi2(s)
    assert new_z1 == pytest.approx(z1 - H * 5.0 * phi2(s, 2.0), rel=1e-12)
    assert new_z0 == pytest.approx(z0 + H * (-3.35 * phi1(s, 2.0) + new_z1), rel=1e-9)
