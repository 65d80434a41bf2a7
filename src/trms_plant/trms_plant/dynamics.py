"""The TRMS model's equations, written once (no ROS import).

State x = (psi, psi', phi, phi', tau1, tau2, M_R):

    M1 = a1 tau1 |tau1| + b1 tau1              M2 = a2 tau2 |tau2| + b2 tau2
    I1 psi'' = M1 - Mg sin psi - B1psi psi' [- B2psi sgn psi'] - Kgy M1 phi' cos psi
               + (H/2) sin(2 psi) phi'^2 (+ I1 d2a)
    I2 phi'' = M2 - B1phi phi' [- B2phi sgn phi'] - M_R (+ I2 d2b)
    tau1' = (K1 u1 - T10 tau1)/T11 (+ d3a)     tau2' = (K2 u2 - T20 tau2)/T21 (+ d3b)
    seed fidelity: M_R = 1.75 Kc M1 (static; x[6] reports it)
    full fidelity: M_R' = (Kc (T0 tau1' + tau1) - M_R)/Tp

Every executable form of these equations comes from the functions of this module:

- :func:`rhs` is the right-hand side, :func:`output_terms` the outputs' derivatives that the
  laws and the observer invert (with the partial derivatives the observer's injection needs);
  both are built from the same terms (:func:`thrust`, :func:`pitch_acceleration`,
  :func:`yaw_acceleration`, :func:`rotor_rates`, :func:`cross_reaction_rate`).
- One run and a batch of runs in Python evaluate them as they stand: ``f`` holds math's
  elementary functions for floats or numpy's for arrays of parameters
  (:func:`trms_common.arith.functions`), ``k`` the constants bound once from the parameters
  (:func:`rhs_constants`, :func:`terms_constants`); ``trms_plant.model.make_rhs`` and
  ``trms_plant.linearization.make_output_derivatives`` do that.
- The compiled kernels (``_kernels.c``) include ``_dynamics.h``, which
  :mod:`trms_plant.codegen` writes by evaluating the same functions on symbols: one C function
  per variant of the model, every operation in the order Python performs it, so the C gives
  Python's bits. ``python -m trms_plant.codegen`` regenerates it; a test finds it current.
- The sensitivities of the right-hand side to the parameters, for identification, by
  evaluating :func:`rhs` on dual numbers (:func:`rhs_sensitivities`).

Bracketed Coulomb terms are in ``full`` fidelity only, regularised as
``B2 tanh(rate / coulomb_velocity)`` so that the force always opposes the motion and RK4 stays
smooth through zero velocity (docs/plant.md explains the choice). A Python ``if`` here decides a
variant of the model (fidelity, locked axis, coupling), never a value: that is what lets one
definition be traced into C.
"""
from __future__ import annotations

from types import SimpleNamespace
from typing import Sequence

import numpy as np

from trms_common.arith import anything, floor_at, functions

from .params import PARAMETER_NAMES

CROSS_REACTION_STATIC = 1.75    # seed fidelity: M_R = 1.75 Kc M1
GAIN_FLOOR = 0.1                # lower bound on (1 - Kgy phi' cos psi) in the input gain

# The elementary functions the equations call (trms_common.arith.functions): math's for one
# run, numpy's for a batch.
MATH = functions(0.0)


# -- the terms ---------------------------------------------------------------------------------
def thrust(tau, a, b, f=MATH):
    """A rotor's sign-preserving thrust moment a tau |tau| + b tau (N m) at its state ``tau``."""
    return a * tau * f.abs(tau) + b * tau


def pitch_acceleration(k, m1, s, c, s2, friction, dphi, kgy, h2):
    """psi'' (rad/s^2) from the main rotor's moment ``m1``, sin psi, cos psi, sin 2 psi, the
    friction moment, the yaw rate, the gyroscopic coefficient ``kgy`` (Kgy) and ``h2`` (H/2):
    (M1 - Mg sin psi - friction - Kgy M1 phi' cos psi + (H/2) sin(2 psi) phi'^2) / I1."""
    return (m1 - k.Mg * s - friction - kgy * m1 * dphi * c + h2 * s2 * (dphi * dphi)) / k.I1


def yaw_acceleration(k, m2, friction, mr):
    """phi'' (rad/s^2): (M2 - friction - M_R) / I2."""
    return (m2 - friction - mr) / k.I2


def rotor_rates(p, tau1, tau2, u1, u2) -> tuple:
    """The rotor lags' tau1' = (K1 u1 - T10 tau1) / T11 and tau2' = (K2 u2 - T20 tau2) / T21
    (1/s) at the voltages ``u1``, ``u2`` (V); ``p`` has the parameters as attributes."""
    return (p.K1 * u1 - p.T10 * tau1) / p.T11, (p.K2 * u2 - p.T20 * tau2) / p.T21


def cross_reaction_rate(p, tau1, dtau1, mr):
    """Full fidelity's M_R' = (Kc (T0 tau1' + tau1) - M_R) / Tp (N m/s)."""
    return (p.Kc * (p.T0 * dtau1 + tau1) - mr) / p.Tp


def static_cross_reaction(p, tau1):
    """Seed fidelity's cross-reaction moment M_R = 1.75 Kc M1(tau1) (N m)."""
    return CROSS_REACTION_STATIC * p.Kc * thrust(tau1, p.a1, p.b1)


def rotor_lag_step(p, tau1, tau2, u1, u2, h: float) -> tuple:
    """The rotor lags of :func:`rotor_rates` over ``h`` seconds with u held: their exact
    solution (the estimator's prediction; the plant integrates the same equations with RK4)."""
    exp = functions(p.T11).exp
    e1, e2 = exp(-h * p.T10 / p.T11), exp(-h * p.T20 / p.T21)
    return (e1 * tau1 + (1.0 - e1) * p.K1 / p.T10 * u1,
            e2 * tau2 + (1.0 - e2) * p.K2 / p.T20 * u2)


# -- the right-hand side -----------------------------------------------------------------------
# The constants rhs() reads (the compiled Rk4's fields, in its order), then its variant flags.
RHS_CONSTANTS = ('I1', 'I2', 'a1', 'b1', 'a2', 'b2', 'Mg', 'B1psi', 'B1phi', 'Kgy', 'H2', 'K1T',
                 'T10T', 'K2T', 'T20T', 'B2psi', 'B2phi', 'kr', 'inv_v', 'Kc', 'T0', 'Tp')
RHS_FLAGS = ('full', 'coulomb1', 'coulomb2', 'pitch_free', 'yaw_free')


def rhs_constants(p, fidelity: str = 'seed', locked: str = 'none',
                  coulomb_velocity: float = 1e-3) -> dict:
    """What :func:`rhs` binds of the parameters ``p`` (:data:`RHS_CONSTANTS`), the model
    variant (:data:`RHS_FLAGS`: fidelity, which Coulomb terms exist, which axes are free) and
    the regularisation velocity (rad/s)."""
    full = fidelity == 'full'
    B2psi = p.B2psi if full else 0.0
    B2phi = p.B2phi if full else 0.0
    return dict(
        I1=p.I1, I2=p.I2, a1=p.a1, b1=p.b1, a2=p.a2, b2=p.b2, Mg=p.Mg, B1psi=p.B1psi,
        B1phi=p.B1phi, Kgy=p.Kgy, H2=0.5 * p.H, K1T=p.K1 / p.T11, T10T=p.T10 / p.T11,
        K2T=p.K2 / p.T21, T20T=p.T20 / p.T21, B2psi=B2psi, B2phi=B2phi,
        kr=CROSS_REACTION_STATIC * p.Kc, inv_v=1.0 / coulomb_velocity, Kc=p.Kc, T0=p.T0,
        Tp=p.Tp, full=full, coulomb1=anything(B2psi != 0.0), coulomb2=anything(B2phi != 0.0),
        pitch_free=locked != 'pitch', yaw_free=locked != 'yaw')


def rhs(f, k, x: Sequence, u1, u2, d: Sequence) -> tuple:
    """The state's derivative dx at ``x`` (7 values), the voltages ``u1``, ``u2`` (V) and the
    disturbances ``d`` = (d2a, d3a, d2b, d3b), with ``f`` the elementary functions and ``k``
    the constants of :func:`rhs_constants` (as attributes)."""
    psi, dpsi, _phi, dphi, tau1, tau2, mr = x
    m1 = thrust(tau1, k.a1, k.b1, f)
    m2 = thrust(tau2, k.a2, k.b2, f)
    dtau1 = k.K1T * u1 - k.T10T * tau1 + d[1]
    dtau2 = k.K2T * u2 - k.T20T * tau2 + d[3]
    if k.pitch_free:
        fr1 = k.B1psi * dpsi
        if k.coulomb1:
            fr1 = fr1 + k.B2psi * f.tanh(dpsi * k.inv_v)
        ddpsi = pitch_acceleration(k, m1, f.sin(psi), f.cos(psi), f.sin(2.0 * psi), fr1, dphi,
                                   k.Kgy, k.H2) + d[0]
    else:
        ddpsi = 0.0
    if k.full:
        dmr = cross_reaction_rate(k, tau1, dtau1, mr)
    else:
        dmr = 0.0
        mr = k.kr * m1
    if k.yaw_free:
        fr2 = k.B1phi * dphi
        if k.coulomb2:
            fr2 = fr2 + k.B2phi * f.tanh(dphi * k.inv_v)
        ddphi = yaw_acceleration(k, m2, fr2, mr) + d[2]
    else:
        ddphi = 0.0
    return (dpsi, ddpsi, dphi, ddphi, dtau1, dtau2, dmr)


# -- the outputs' derivatives ------------------------------------------------------------------
# Both outputs, pitch y1 = psi and yaw y2 = phi, have relative degree 3:
#     y1''' = F1(x) + g11(x) u1,    y2''' = F2(x) + g21(x) u1 + g22(x) u2
# (trms_plant.linearization says why g12 = 0 and where g11 is floored).
TERMS_CONSTANTS = ('I1', 'I2', 'a1', 'b1', 'a2', 'b2', 'Mg', 'B1psi', 'B1phi', 'k1', 'k2',
                   'n_r1', 'n_r2', 'Kc', 'T0', 'Tp', 'kr', 'kgy', 'h2', 'a1x2', 'a2x2', 'n_mg',
                   'h2x2', 'n_kgy', 'd1_dpsi', 'd2_dphi', 'dmr_du1_full', 'floor')
TERMS_FLAGS = ('full', 'coupling')
TERMS = ('y1dd', 'y2dd', 'F1', 'F2', 'g11', 'g21', 'g22',
         'd1_psi', 'd1_dpsi', 'd1_tau1', 'd2_dphi', 'd2_tau2')


def terms_constants(p, fidelity: str = 'seed', coupling: bool = True) -> dict:
    """What :func:`output_terms` binds of ``p`` (:data:`TERMS_CONSTANTS`) and its variant
    (:data:`TERMS_FLAGS`); ``coupling=False`` leaves the gyroscopic and centrifugal terms and
    the cross reaction out (the paper's decoupled design)."""
    r1, r2 = p.T10 / p.T11, p.T20 / p.T21      # tau' = k u - r tau
    k1, k2 = p.K1 / p.T11, p.K2 / p.T21          # d tau' / du
    kgy = p.Kgy if coupling else 0.0
    h2 = 0.5 * p.H if coupling else 0.0
    return dict(I1=p.I1, I2=p.I2, a1=p.a1, b1=p.b1, a2=p.a2, b2=p.b2, Mg=p.Mg, B1psi=p.B1psi,
                B1phi=p.B1phi, k1=k1, k2=k2, n_r1=-r1, n_r2=-r2, Kc=p.Kc, T0=p.T0, Tp=p.Tp,
                kr=CROSS_REACTION_STATIC * p.Kc, kgy=kgy, h2=h2, a1x2=2.0 * p.a1,
                a2x2=2.0 * p.a2, n_mg=-p.Mg, h2x2=2.0 * h2, n_kgy=-kgy,
                d1_dpsi=-p.B1psi / p.I1, d2_dphi=-p.B1phi / p.I2,
                dmr_du1_full=p.Kc * p.T0 * k1 / p.Tp, floor=GAIN_FLOOR,
                full=fidelity == 'full', coupling=bool(coupling))


def output_terms(f, k, x: Sequence) -> tuple:
    """The values of :data:`TERMS` at ``x``: the outputs' second derivatives (rad/s^2, the
    model's accelerations without Coulomb friction), the drift of their third derivatives
    (rad/s^3), the input gains (rad/s^3 per V), then the partial derivatives of the second
    derivatives that the observer's injection needs (d y1''/d psi, d y1''/d psi',
    d y1''/d tau1, d y2''/d phi', d y2''/d tau2), the gyroscopic factor of d y1''/d tau1
    floored as in g11."""
    psi, dpsi, _phi, dphi, tau1, tau2, mr = x
    at1, at2 = f.abs(tau1), f.abs(tau2)
    m1 = thrust(tau1, k.a1, k.b1, f)
    m2 = thrust(tau2, k.a2, k.b2, f)
    dm1 = k.a1x2 * at1 + k.b1                    # dM1/dtau1
    dm2 = k.a2x2 * at2 + k.b2
    dtau1_0 = k.n_r1 * tau1                      # tau1' with u1 = 0
    dtau2_0 = k.n_r2 * tau2
    s, c = f.sin(psi), f.cos(psi)
    if not k.coupling:
        mr_eff = dmr_0 = dmr_du1 = 0.0
    elif k.full:
        mr_eff = mr
        dmr_0 = cross_reaction_rate(k, tau1, dtau1_0, mr)   # M_R' with u1 = 0
        dmr_du1 = k.dmr_du1_full
    else:
        mr_eff = k.kr * m1
        dmr_0 = k.kr * dm1 * dtau1_0
        dmr_du1 = k.kr * dm1 * k.k1
    s2, c2 = f.sin(2.0 * psi), f.cos(2.0 * psi)
    dphi2 = dphi * dphi
    y1dd = pitch_acceleration(k, m1, s, c, s2, k.B1psi * dpsi, dphi, k.kgy, k.h2)
    y2dd = yaw_acceleration(k, m2, k.B1phi * dphi, mr_eff)
    # Partial derivatives of y1'' and y2'' (of pitch_acceleration and yaw_acceleration).
    d1_psi = (k.n_mg * c + k.kgy * m1 * dphi * s + k.h2x2 * c2 * dphi2) / k.I1
    d1_dphi = (k.n_kgy * m1 * c + k.h2x2 * s2 * dphi) / k.I1
    gyro = f.floor_at(1.0 - k.kgy * dphi * c, k.floor)
    d1_tau1 = dm1 * gyro / k.I1
    d2_tau2 = dm2 / k.I2
    F1 = d1_psi * dpsi + k.d1_dpsi * y1dd + d1_dphi * y2dd + d1_tau1 * dtau1_0
    F2 = k.d2_dphi * y2dd + d2_tau2 * dtau2_0 - dmr_0 / k.I2
    return (y1dd, y2dd, F1, F2, d1_tau1 * k.k1, -dmr_du1 / k.I2, d2_tau2 * k.k2,
            d1_psi, k.d1_dpsi, d1_tau1, k.d2_dphi, d2_tau2)


# -- sensitivities -----------------------------------------------------------------------------
class Dual:
    """A value (a float, or an array for a batch) and its derivatives with respect to some
    parameters (``d``: an array, one row per parameter): forward-mode differentiation of the
    definition as it stands, so the sensitivities need no second form of the equations."""

    __slots__ = ('v', 'd')

    def __init__(self, v, d):
        self.v, self.d = v, d

    @staticmethod
    def _parts(o):
        return (o.v, o.d) if isinstance(o, Dual) else (o, 0.0)

    def __add__(self, o):
        v, d = self._parts(o)
        return Dual(self.v + v, self.d + d)

    __radd__ = __add__

    def __sub__(self, o):
        v, d = self._parts(o)
        return Dual(self.v - v, self.d - d)

    def __rsub__(self, o):
        v, d = self._parts(o)
        return Dual(v - self.v, d - self.d)

    def __mul__(self, o):
        v, d = self._parts(o)
        return Dual(self.v * v, self.d * v + self.v * d)

    __rmul__ = __mul__

    def __truediv__(self, o):
        v, d = self._parts(o)
        return Dual(self.v / v, (self.d * v - self.v * d) / (v * v))

    def __rtruediv__(self, o):
        v, d = self._parts(o)
        return Dual(v / self.v, (d * self.v - v * self.d) / (self.v * self.v))

    def __neg__(self):
        return Dual(-self.v, -self.d)

    def __ne__(self, o):                # rhs_constants asks whether a Coulomb term exists
        return self.v != self._parts(o)[0]


def _dual_functions() -> SimpleNamespace:
    def lift(fn, deriv):
        def g(a):
            if not isinstance(a, Dual):
                return fn(a)
            return Dual(fn(a.v), deriv(a.v) * a.d)
        return g

    def floor_at_(a, low):
        if not isinstance(a, Dual):
            return floor_at(a, low)
        below = a.v < low
        return Dual(np.where(below, low, a.v), np.where(below, 0.0, a.d))
    return SimpleNamespace(sin=lift(np.sin, np.cos), cos=lift(np.cos, lambda v: -np.sin(v)),
                           tanh=lift(np.tanh, lambda v: 1.0 - np.tanh(v) ** 2),
                           abs=lift(np.abs, np.sign), floor_at=floor_at_)


DUAL = _dual_functions()


def rhs_sensitivities(p, names: Sequence[str], x, u1, u2, d=(0.0,) * 4, fidelity: str = 'seed',
                      locked: str = 'none', coulomb_velocity: float = 1e-3) -> tuple:
    """(dx, ddx/dp) of one run: :func:`rhs` at ``x`` (floats) and its derivatives with
    respect to the parameters ``names`` of ``p`` (an array, a row per parameter, a column per
    state), by evaluating :func:`rhs` on :class:`Dual` numbers."""
    n = len(names)
    seeds = {name: Dual(getattr(p, name), np.eye(n)[i]) for i, name in enumerate(names)}
    q = SimpleNamespace(**{f: seeds.get(f, getattr(p, f)) for f in PARAMETER_NAMES})
    k = SimpleNamespace(**rhs_constants(q, fidelity, locked, coulomb_velocity))
    out = rhs(DUAL, k, x, u1, u2, d)
    values = np.array([o.v if isinstance(o, Dual) else o for o in out])
    grads = np.stack([o.d if isinstance(o, Dual) else np.zeros(n) for o in out], axis=-1)
    return values, grads
