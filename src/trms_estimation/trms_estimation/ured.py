"""Uniform robust exact differentiator (Cruz-Zavala, Moreno, Fridman, IEEE TAC 2011).

Continuous time (seed eq. 55-56), with sigma = z0 - f:

    z0' = -k1 phi1(sigma) + z1
    z1' = -k2 phi2(sigma)
    phi1(s) = |s|^(1/2) sgn s + mu |s|^(3/2) sgn s
    phi2(s) = 1/2 sgn s + 2 mu s + 3/2 mu^2 |s|^2 sgn s          (= phi1'(s) phi1(s))

**Discretization: implicit Euler with the set-valued sign** (the implicit scheme of Acary and
Brogliato; Mojallizadeh, Brogliato, Acary, IJRNC 2021, show it is the one free of numerical
chattering). With h the step and w = z0_k + h z1_k - f_(k+1), the new sigma solves

    sigma + h k1 phi1(sigma) + h^2 k2 phi2(sigma)  contains  w

whose left side is maximal monotone with G(0) = [-h^2 k2/2, h^2 k2/2]:

- |w| <= h^2 k2 / 2: sigma = 0 exactly, and the sign takes the value 2 w / (h^2 k2) in [-1, 1];
- otherwise sigma = sgn(w) q^2 where q > 0 is the unique root of the increasing polynomial
  q^2 + h k1 (q + mu q^3) + h^2 k2 (1/2 + 2 mu q^2 + 3/2 mu^2 q^4) = |w|, found by Newton.

Then z1_(k+1) = z1_k - h k2 phi2(sigma), z0_(k+1) = f_(k+1) + sigma. On a sampled ramp the
fixed point is exact (sigma = 0, z1 = slope), so the derivative does not chatter at all; the
explicit Euler scheme chatters with amplitude O(h k2) there. docs/estimation.md has the tuning.
"""
from __future__ import annotations

import numpy as np

from trms_common.arith import copysign, is_array, select, sqrt

NEWTON_ITERATIONS = 50


def phi1(s: float, mu: float) -> float:
    """The URED's first injection: |s|^(1/2) sgn s + mu |s|^(3/2) sgn s (0 at s = 0)."""
    a = abs(s)
    return select(s != 0.0, copysign(sqrt(a) + mu * a * sqrt(a), s), 0.0)


def phi2(s: float, mu: float, sign_value: float | None = None) -> float:
    """phi2 at s; at s = 0 the set-valued sign takes ``sign_value`` (default 0)."""
    at_zero = 0.5 * (0.0 if sign_value is None else sign_value)
    return select(s == 0.0, at_zero, copysign(0.5 + 1.5 * mu * mu * s * s, s) + 2.0 * mu * s)


def _newton_step(q, target, hk1, a, mu):
    """g / g' for g(q) = q^2 + hk1 (q + mu q^3) + a (1/2 + 2 mu q^2 + 3/2 mu^2 q^4) - |w|:
    increasing and convex on q >= 0 with g(0) < 0 <= g(sqrt|w|), so Newton from sqrt|w|
    decreases monotonically to the root."""
    q2 = q * q
    g = (q2 + hk1 * (q + mu * q2 * q)
         + a * (0.5 + 2.0 * mu * q2 + 1.5 * mu * mu * q2 * q2) - target)
    dg = (2.0 * q + hk1 * (1.0 + 3.0 * mu * q2)
          + a * (4.0 * mu * q + 6.0 * mu * mu * q2 * q))
    return g / dg


def _root(target, hk1, a, mu):
    """q > 0 with g(q) = 0, Newton from sqrt(target) until a step is below 1e-15 (1 + q); for
    an array, each element stops at its own last step, as it would alone."""
    q = sqrt(target)
    if not is_array(q):
        for _ in range(NEWTON_ITERATIONS):
            step = _newton_step(q, target, hk1, a, mu)
            q -= step
            if step <= 1e-15 * (1.0 + q):
                break
        return q
    active = np.ones(q.shape, dtype=bool)
    for _ in range(NEWTON_ITERATIONS):
        step = _newton_step(q, target, hk1, a, mu)
        q = np.where(active, q - step, q)
        active &= ~(step <= 1e-15 * (1.0 + q))
        if not active.any():
            break
    return q


class Ured:
    """One URED channel: ``update(f, h)`` takes the new sample and returns (z0, z1).

    Parameters
    ----------
    k1, k2 : float
        Gains (k2 > 2 L for |f''| <= L; k1 about 1.5 sqrt(k2)).
    mu : float
        Weight of the high-degree terms that make convergence uniform in the initial error.
    """

    def __init__(self, k1: float, k2: float, mu: float):
        self.retune(k1, k2, mu)
        self.reset()

    def retune(self, k1: float, k2: float, mu: float) -> None:
        """New gains from the next update on; the estimate carries on."""
        if k1 <= 0 or k2 <= 0 or mu < 0:
            raise ValueError('URED gains: k1 > 0, k2 > 0, mu >= 0')
        self.k1, self.k2, self.mu = k1, k2, mu

    def reset(self, z0: float = 0.0, z1: float = 0.0) -> None:
        """The estimates of the signal and its rate; the next update initializes from its
        measurement."""
        self.z0, self.z1 = z0, z1
        self.initialized = False

    def initialize(self, f: float, rate: float = 0.0) -> None:
        """Start from the first measurement (and a rate guess, 0 by default)."""
        self.z0, self.z1 = f, rate
        self.initialized = True

    def update(self, f: float, h: float) -> tuple:
        """(signal, rate) after one step of ``h`` seconds to the measurement ``f`` (the
        first one initializes the estimate there)."""
        if not self.initialized:
            self.initialize(f)
            return self.z0, self.z1
        k1, k2, mu = self.k1, self.k2, self.mu
        w = self.z0 + h * self.z1 - f
        a = h * h * k2
        if is_array(w):             # a batch: each element takes its branch
            q = _root(np.abs(w), h * k1, a, mu)
            sigma = np.where(np.abs(w) <= 0.5 * a, 0.0, np.copysign(q * q, w))
        elif abs(w) <= 0.5 * a:
            sigma = 0.0
        else:
            q = _root(abs(w), h * k1, a, mu)
            sigma = copysign(q * q, w)
        # (at sigma = 0 the set-valued sign takes 2 w / a)
        dz1 = -h * k2 * phi2(sigma, mu, 2.0 * w / a)
        self.z1 = self.z1 + dz1
        self.z0 = f + sigma
        return self.z0, self.z1
