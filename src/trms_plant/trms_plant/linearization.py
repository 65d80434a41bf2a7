"""Input-output linearization of the TRMS model: the outputs' derivatives up to the third.

Both outputs, pitch y1 = psi and yaw y2 = phi, have relative degree 3:

    y1''' = F1(x) + g11(x) u1
    y2''' = F2(x) + g21(x) u1 + g22(x) u2

``g12 = 0`` because u2 reaches pitch only through tau2 -> phi'' -> (gyroscopic term), one
derivative later. ``g21 != 0`` because the cross-reaction moment M_R depends on tau1 (statically
in the seed fidelity, through its lead-lag in the full fidelity), and tau1' contains u1. The
decoupling matrix ``[[g11, 0], [g21, g22]]`` is lower triangular, invertible when g11 and g22 are
non-zero: ``g22 = (2 a2 |tau2| + b2) K2 / (I2 T21) > 0`` always, and
``g11 = (2 a1 |tau1| + b1)(1 - Kgy phi' cos psi) K1 / (I1 T11)``, whose second factor vanishes
only at |phi'| >= 1/Kgy (25 rad/s with the seed set): it is floored at ``GAIN_FLOOR``.

``coupling=False`` is the paper's decoupled design (its eq. 12-13): the gyroscopic and
centrifugal terms and the cross reaction are left out of the model and treated as disturbances.
Coulomb friction is never inverted (its regularised derivative is stiff near zero rate); it is a
disturbance for the controller. docs/control.md derives every term; a sympy test checks them.
"""
from __future__ import annotations

from trms_common.arith import floor_at, functions

from . import model
from .model import CROSS_REACTION_STATIC, compiled_kernels_available, cross_reaction_rate
from .params import PlantParams

GAIN_FLOOR = 0.1  # lower bound on (1 - Kgy phi' cos psi)


def output_derivatives(x, p: PlantParams, fidelity: str = 'seed', coupling: bool = True) -> tuple:
    """Terms of the linearized outputs at state ``x``.

    Parameters
    ----------
    x : sequence of float
        (psi, psi', phi, phi', tau1, tau2, M_R); M_R is used in the full fidelity only.
    p : PlantParams
        Model parameters.
    fidelity : {'seed', 'full'}
        Cross-reaction model: static (seed) or lead-lag state (full).
    coupling : bool
        Include the cross-coupling terms (True) or leave them to the robustness of the law.

    Returns
    -------
    tuple
        (y1dd, y2dd, F1, F2, g11, g21, g22): the outputs' second derivatives (rad/s^2), the
        drift of their third derivatives (rad/s^3) and the input gains (rad/s^3 per V).
    """
    return make_output_derivatives(p, fidelity, coupling)(x)


def make_output_derivatives(p: PlantParams, fidelity: str = 'seed', coupling: bool = True,
                            partials: bool = False, compiled: bool | None = None):
    """:func:`output_derivatives` specialised for ``p``: ``f(x) -> tuple``, with every
    parameter bound once (the laws and the observer call it at 1 kHz). With ``partials``,
    the tuple goes on with the partial derivatives of the outputs' second derivatives that
    the observer's injection needs: (d y1''/d psi, d y1''/d psi', d y1''/d tau1,
    d y2''/d phi', d y2''/d tau2), the gyroscopic factor of d y1''/d tau1 floored as in g11.

    For one run (float parameters) ``f`` is the compiled twin when it is available, as the
    plant's RK4 step (``compiled`` as in :func:`trms_plant.model.make_stepper`): the same
    expressions in the same order, the same bits; for a batch, always the Python below."""
    I1, I2, a1, b1, a2, b2 = p.I1, p.I2, p.a1, p.b1, p.a2, p.b2
    Mg, B1psi, B1phi = p.Mg, p.B1psi, p.B1phi
    r1, r2 = p.T10 / p.T11, p.T20 / p.T21      # tau' = k u - r tau
    k1, k2 = p.K1 / p.T11, p.K2 / p.T21          # d tau' / du
    full = fidelity == 'full'
    Kc, T0, Tp = p.Kc, p.T0, p.Tp
    kr = CROSS_REACTION_STATIC * p.Kc
    kgy = p.Kgy if coupling else 0.0
    h2 = 0.5 * p.H if coupling else 0.0
    # numpy's for a batch (parameters as arrays), math's for one run
    sin, cos, _, _ = functions(p.I1)
    # Constant factors, bound once (each as the expressions below would group it).
    a1x2, a2x2, n_r1, n_r2, n_mg, h2x2 = 2.0 * a1, 2.0 * a2, -r1, -r2, -Mg, 2.0 * h2
    n_kgy = -kgy
    d1_dpsi, d2_dphi = -B1psi / I1, -B1phi / I2
    if compiled is None:
        compiled = compiled_kernels_available()
    if compiled and isinstance(I1, float):
        if model.OutputDerivatives is None:
            raise RuntimeError('trms_plant._kernels is not built (no C compiler where the package '
                               'was installed)')
        return model.OutputDerivatives(
            I1=I1, I2=I2, a1=a1, b1=b1, a2=a2, b2=b2, Mg=Mg, B1psi=B1psi, B1phi=B1phi, k1=k1,
            k2=k2, n_r1=n_r1, n_r2=n_r2, Kc=Kc, T0=T0, Tp=Tp, kr=kr, kgy=kgy, h2=h2,
            a1x2=a1x2, a2x2=a2x2, n_mg=n_mg, h2x2=h2x2, n_kgy=n_kgy, d1_dpsi=d1_dpsi,
            d2_dphi=d2_dphi, dmr_du1_full=Kc * T0 * k1 / Tp, floor=GAIN_FLOOR, full=full,
            coupling=bool(coupling), partials=partials).terms

    def f(x) -> tuple:
        psi, dpsi, _phi, dphi, tau1, tau2, mr = x
        at1, at2 = abs(tau1), abs(tau2)
        m1 = a1 * tau1 * at1 + b1 * tau1
        m2 = a2 * tau2 * at2 + b2 * tau2
        dm1 = a1x2 * at1 + b1                    # dM1/dtau1
        dm2 = a2x2 * at2 + b2
        dtau1_0 = n_r1 * tau1                    # tau1' with u1 = 0
        dtau2_0 = n_r2 * tau2
        s, c = sin(psi), cos(psi)
        if not coupling:
            mr_eff = dmr_0 = dmr_du1 = 0.0
        elif full:
            mr_eff = mr
            dmr_0 = cross_reaction_rate(p, tau1, dtau1_0, mr)   # M_R' with u1 = 0
            dmr_du1 = Kc * T0 * k1 / Tp
        else:
            mr_eff = kr * m1
            dmr_0 = kr * dm1 * dtau1_0
            dmr_du1 = kr * dm1 * k1
        s2, c2 = sin(2.0 * psi), cos(2.0 * psi)
        dphi2 = dphi * dphi
        # Second derivatives (the model's accelerations without Coulomb friction).
        y1dd = (m1 - Mg * s - B1psi * dpsi - kgy * m1 * dphi * c + h2 * s2 * dphi2) / I1
        y2dd = (m2 - B1phi * dphi - mr_eff) / I2
        # Partial derivatives of y1'' and y2''.
        d1_psi = (n_mg * c + kgy * m1 * dphi * s + h2x2 * c2 * dphi2) / I1
        d1_dphi = (n_kgy * m1 * c + h2x2 * s2 * dphi) / I1
        gyro = floor_at(1.0 - kgy * dphi * c, GAIN_FLOOR)
        d1_tau1 = dm1 * gyro / I1
        d2_tau2 = dm2 / I2
        F1 = d1_psi * dpsi + d1_dpsi * y1dd + d1_dphi * y2dd + d1_tau1 * dtau1_0
        F2 = d2_dphi * y2dd + d2_tau2 * dtau2_0 - dmr_0 / I2
        if partials:
            return (y1dd, y2dd, F1, F2, d1_tau1 * k1, -dmr_du1 / I2, d2_tau2 * k2,
                    d1_psi, d1_dpsi, d1_tau1, d2_dphi, d2_tau2)
        return y1dd, y2dd, F1, F2, d1_tau1 * k1, -dmr_du1 / I2, d2_tau2 * k2

    return f
