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
only at |phi'| >= 1/Kgy (25 rad/s with the seed set): it is floored at
``trms_plant.dynamics.GAIN_FLOOR``.

``coupling=False`` is the paper's decoupled design (its eq. 12-13): the gyroscopic and
centrifugal terms and the cross reaction are left out of the model and treated as disturbances.
Coulomb friction is never inverted (its regularised derivative is stiff near zero rate); it is a
disturbance for the controller. docs/control.md derives every term; a sympy test checks them.
"""
from __future__ import annotations

from trms_common.arith import functions

from . import codegen, model
from .dynamics import terms_constants
from .model import compiled_kernels_available
from .params import PlantParams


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

    The terms are :func:`trms_plant.dynamics.output_terms` (written once there). For one run
    (float parameters) ``f`` is the compiled twin when it is available, as the plant's RK4 step
    (``compiled`` as in :func:`trms_plant.model.make_stepper`); otherwise, and always for a
    batch, the Python function generated from the same definition
    (:func:`trms_plant.codegen.python_terms`): the same bits either way."""
    c = terms_constants(p, fidelity, coupling)
    if compiled is None:
        compiled = compiled_kernels_available()
    if compiled and isinstance(p.I1, float):
        if model.OutputDerivatives is None:
            raise RuntimeError('trms_plant._kernels is not built (no C compiler where the package '
                               'was installed)')
        return model.OutputDerivatives(**c, partials=partials).terms
    # generated from dynamics.output_terms for the variant, with numpy's functions for a
    # batch (parameters as arrays), math's for one run
    return codegen.python_terms(c, functions(p.I1), partials)
