"""The sliding-mode building blocks: surfaces, reaching laws and one axis's law (no ROS import).

Per axis the error coordinates are E = (z, e, e', e''), ``z`` the integral of e. A surface
gives ``s`` and the ``drift`` of s' that does not contain e''' (s' = e''' + drift); a reaching
law gives ``r(s)``; :class:`SlidingAxis` puts them together as v = -drift + r(s), the wanted
e'''. :mod:`trms_control.laws` assembles the laws from them (smc = linear + sign, ismc =
integral + smooth, tsmc = terminal + smooth, sta = linear + super-twisting) and inverts the
model; docs/control.md derives each.

Every class takes floats for one run or numpy arrays of shape (N,) for a batch (one gain per
run); its decisions on a value go through :mod:`trms_common.arith`.
"""
from __future__ import annotations

import math

import numpy as np

from trms_common.arith import clamp, is_array, select, sgn, sqrt
from trms_common.config import ConfigError


def sat(v: float, width: float) -> float:
    """sat(v / width) in [-1, 1]; width 0 gives the sign."""
    if is_array(width):         # a batch with a width per run
        wide = width > 0.0
        return np.where(wide, clamp(v / np.where(wide, width, 1.0), 1.0), np.sign(v))
    if width <= 0.0:
        return sgn(v)
    q = v / width
    if q.__class__ is float:    # one run (the 1 kHz path): the clamp written out
        return 1.0 if q > 1.0 else -1.0 if q < -1.0 else q
    return clamp(q, 1.0)


def has_integral(c0) -> bool:
    """Whether the optional integral term c0 is on (the runs of a batch must agree)."""
    return uniform(c0 > 0.0, 'whether the surface has an integral term (c0 > 0)')


def check_stable(law: str, c2, c1, c0, names: tuple = ('c2*c1', 'c0')) -> None:
    """An integral surface's error polynomial l^3 + c2 l^2 + c1 l + c0 is Hurwitz iff
    c2 c1 > c0 (for every run of a batch); ConfigError otherwise."""
    if not np.all(c2 * c1 > c0):
        raise ConfigError(f'{law}: {names[0]} must exceed {names[1]} for a stable surface '
                          f'(got {names[0]} = {c2 * c1:g}, {names[1]} = {c0:g})')


def uniform(flag, what: str) -> bool:
    """A design decision taken from gains: one bool, also for a batch's gains per run (which
    must then agree)."""
    if not is_array(flag):
        return bool(flag)
    if flag.all() or not flag.any():
        return bool(flag.all())
    raise ConfigError(f'the runs of a batch must agree on {what}')


# -- surfaces ----------------------------------------------------------------------------------
class LinearSurface:
    """s = e'' + c2 e' + c1 e; the polynomial l^2 + c2 l + c1 is Hurwitz for c1, c2 > 0."""

    uses_integral = False
    ki = 0.0                    # the integral term's gain

    def __init__(self, c1: float, c2: float):
        self.c1, self.c2 = c1, c2

    def terms(self, z, e, e1, e2) -> tuple:
        """(s, s' - e''') at the error coordinates: the surface and its drift."""
        return e2 + self.c2 * e1 + self.c1 * e, self.c2 * e2 + self.c1 * e1


class IntegralSurface:
    """s = e'' + a2 e' + a1 e + a0 z; Hurwitz (l^3 + a2 l^2 + a1 l + a0) iff a2 a1 > a0.

    ISMC's surface; also the linear surface with its integral term (SMC and STA with c0 > 0:
    a0 = c0, a1 = c1, a2 = c2)."""

    uses_integral = True

    def __init__(self, a0: float, a1: float, a2: float, law: str = 'ismc'):
        check_stable(law, a2, a1, a0, ('a2*a1', 'a0') if law == 'ismc' else ('c2*c1', 'c0'))
        self.a0, self.a1, self.a2 = a0, a1, a2
        self.ki = a0

    def terms(self, z, e, e1, e2) -> tuple:
        """(s, s' - e''') at the error coordinates (z: the integral of e)."""
        return (e2 + self.a2 * e1 + self.a1 * e + self.a0 * z,
                self.a2 * e2 + self.a1 * e1 + self.a0 * e)


class TerminalSurface:
    """s = e'' + c2 e' + c1 e + beta sig^gamma(e), nonsingular inside |e| < eps.

    For |e| < eps, sig^gamma is replaced by the odd cubic ``a e + b e^3`` that meets it with
    equal value and slope at eps, so its derivative stays bounded by ``beta a``.
    """

    def __init__(self, c1: float, c2: float, beta: float, gamma: float, eps: float,
                 c0: float = 0.0):
        if not np.all((0.0 < gamma) & (gamma < 1.0)):
            raise ConfigError(f'tsmc: gamma must lie in (0, 1), got {gamma:g}')
        self.c1, self.c2, self.beta, self.gamma, self.eps = c1, c2, beta, gamma, eps
        # with c0 > 0 the integral term c0 z (its linear part l^3 + c2 l^2 + c1 l + c0 is
        # Hurwitz iff c2 c1 > c0)
        self.uses_integral = has_integral(c0)
        if self.uses_integral:
            check_stable('tsmc', c2, c1, c0)
        self.ki = c0
        self._a = eps ** (gamma - 1.0) * (3.0 - gamma) / 2.0
        self._b = (gamma - 1.0) * eps ** (gamma - 3.0) / 2.0

    def terminal(self, e: float) -> tuple:
        """(sig^gamma(e), its derivative) with the nonsingular core."""
        ae = abs(e)
        outer = ae >= self.eps
        ae = select(outer, ae, self.eps)    # each element takes its branch (no 0 ** -0.3)
        g = self.gamma
        return (select(outer, sgn(e) * ae ** g, self._a * e + self._b * e ** 3),
                select(outer, g * ae ** (g - 1.0), self._a + 3.0 * self._b * e * e))

    def terms(self, z, e, e1, e2) -> tuple:
        """(s, s' - e''') at the error coordinates, with the integral term when c0 > 0."""
        sg, dsg = self.terminal(e)
        s = e2 + self.c2 * e1 + self.c1 * e + self.beta * sg
        drift = self.c2 * e2 + self.c1 * e1 + self.beta * dsg * e1
        if self.uses_integral:
            return s + self.ki * z, drift + self.ki * e
        return s, drift


# -- reaching laws -----------------------------------------------------------------------------
class SignReaching:
    """r = -k sgn(s): the chattering baseline."""

    continuous = False
    stateful = False            # no state for :meth:`update` to advance

    def __init__(self, k: float):
        self.k = k

    def reset(self) -> None:
        """Nothing to reset (stateless)."""

    def value(self, s: float) -> float:
        """r(s) (rad/s^3): -k sgn(s)."""
        return -self.k * sgn(s)

    def update(self, s: float, dt: float) -> None:
        """Nothing to advance (stateless)."""


class SmoothReaching:
    """r = -eta sat(s/phi) - zeta s (constant plus proportional rate; phi = 0: pure sign)."""

    stateful = False

    def __init__(self, eta: float, zeta: float, boundary: float):
        self.eta, self.zeta, self.boundary = eta, zeta, boundary
        self.continuous = uniform((boundary > 0.0) | (eta == 0.0),
                                  'whether the reaching law is continuous (boundary > 0 or '
                                  'eta = 0)')

    def reset(self) -> None:
        """Nothing to reset (stateless)."""

    def value(self, s: float) -> float:
        """r(s) (rad/s^3): -eta sat(s / boundary) - zeta s."""
        return -self.eta * sat(s, self.boundary) - self.zeta * s

    def inverse(self, r: float) -> float | None:
        """s with value(s) = r (the law is strictly decreasing when zeta > 0)."""
        eta, zeta, phi = self.eta, self.zeta, self.boundary
        if phi > 0.0 and abs(r) <= eta + zeta * phi:
            return -r / (eta / phi + zeta)
        if phi <= 0.0 and abs(r) <= eta:
            return 0.0
        if zeta <= 0.0:
            return None
        return -(r - eta * sgn(r)) / zeta

    def update(self, s: float, dt: float) -> None:
        """Nothing to advance (stateless)."""


class SuperTwisting:
    """r = -alpha |s|^(1/2) sgn s + w, w' = -beta sgn s (continuous, second-order sliding)."""

    continuous = True
    stateful = True

    def __init__(self, alpha: float, beta: float):
        self.alpha, self.beta = alpha, beta
        self.w = 0.0

    def reset(self) -> None:
        """w = 0."""
        self.w = 0.0

    def value(self, s: float) -> float:
        """r(s) (rad/s^3): -alpha |s|^(1/2) sgn s + w."""
        return -self.alpha * sqrt(abs(s)) * sgn(s) + self.w

    def update(self, s: float, dt: float) -> None:
        """w over one step of ``dt`` seconds: w' = -beta sgn s (explicit Euler)."""
        self.w = self.w - self.beta * sgn(s) * dt


# -- per-axis laws -----------------------------------------------------------------------------
class SlidingAxis:
    """One axis of a sliding-mode law: wanted e''' from the error coordinates."""

    def __init__(self, surface, reaching):
        self.surface, self.reaching = surface, reaching
        self.z = 0.0
        self.s = self.r = self.drift = 0.0

    def reset(self) -> None:
        """The integral of the error and the reaching law's state to zero."""
        self.z = 0.0
        self.reaching.reset()

    def v(self, e: float, e1: float, e2: float) -> float:
        """The wanted e''' (rad/s^3) at e (rad), e' (rad/s), e'' (rad/s^2): r(s) - drift;
        keeps s, the drift and r for the controller's state topic."""
        self.s, self.drift = s, drift = self.surface.terms(self.z, e, e1, e2)
        self.r = r = self.reaching.value(s)
        return r - drift

    def advance(self, e: float, dt: float, saturated: bool) -> None:
        """The states over one step of ``dt`` seconds: the integral of e (held while the
        command is ``saturated``: anti-windup) and the reaching law's."""
        if self.surface.uses_integral:
            self.z = self.z + select(saturated, 0.0, e * dt)
        if self.reaching.stateful:
            self.reaching.update(self.s, dt)

    def absorb(self, e: float, e1: float, e2: float, v_target: float) -> bool:
        """Set internal states so that v(E) equals ``v_target`` (bumpless switch)."""
        sf = self.surface
        s_now, drift = sf.terms(self.z, e, e1, e2)
        r_target = v_target + drift
        if isinstance(self.reaching, SuperTwisting):
            self.w_adjust(r_target, s_now)
            return True
        if not sf.uses_integral or not isinstance(self.reaching, SmoothReaching):
            return False
        s = self.reaching.inverse(r_target)
        if s is None:
            return False
        base = sf.terms(0.0, e, e1, e2)[0]
        self.z = (s - base) / sf.ki
        return True

    def w_adjust(self, r_target: float, s: float) -> None:
        """The super-twisting state w that makes r(s) = ``r_target`` (bumpless switch)."""
        self.reaching.w = r_target + self.reaching.alpha * math.sqrt(abs(s)) * sgn(s)


# The compiled law's names for the classes above (trms_control/_kernels.c).
SURFACE_KINDS = {LinearSurface: 'linear', IntegralSurface: 'integral', TerminalSurface: 'terminal'}
REACHING_KINDS = {SignReaching: 'sign', SmoothReaching: 'smooth', SuperTwisting: 'super_twisting'}
