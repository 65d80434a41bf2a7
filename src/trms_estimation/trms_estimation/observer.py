"""Nonlinear observer per subsystem (seed eq. 57-61): the model plus output injection through the
inverse Jacobian of the linearizing coordinates.

For pitch the coordinates are xi = (psi, psi', f_psi(x)) = (y, y', y''), for yaw
(phi, phi', f_phi(x)). In xi coordinates the subsystem is a chain of integrators plus the
input term, so the injection ``L (y - y_hat)`` with L = (3 lam, 3 lam^2, lam^3) places the
error poles of each subsystem at -lam; mapping it back to the model's states uses the inverse
of d xi / d(angle, rate, rotor state), which is lower triangular:

    d angle = l1 e,   d rate = l2 e,   d tau = (l3 e - df/d angle l1 e - df/d rate l2 e) / df/d tau

df/d tau1 = M1'(tau1) (1 - Kgy phi' cos psi) / I1 and df/d tau2 = M2'(tau2) / I2 never vanish
(the same floor as the controller's input gain). The cross-reaction moment M_R (full fidelity)
is not observable from yaw alone on a short horizon; it is propagated through its model from
the estimated tau1, which is stable (a lead-lag with pole -1/Tp).

Time stepping, per sample k: predict with the model over one period with the voltage applied
over that period (RK4, the plant core's integrator), then correct with the new angles. The
estimate at t_k therefore uses y_k and u_(k-1): it is causal, as the rig needs.
"""
from __future__ import annotations

from trms_plant.linearization import make_output_derivatives
from trms_plant.model import make_stepper, static_reporter
from trms_plant.params import PlantParams

ZERO_D = (0.0, 0.0, 0.0, 0.0)


class NonlinearObserver:
    """Both subsystems' observers on the full model state x = (psi, psi', phi, phi', tau1, tau2,
    M_R).

    Parameters
    ----------
    params : PlantParams
        Model parameters.
    fidelity : {'seed', 'full'}
        Model used for the prediction.
    lam : tuple of float
        Error pole (rad/s) of the pitch and the yaw subsystem.
    coulomb_velocity : float
        Regularisation of Coulomb friction in the prediction (full fidelity).
    """

    def __init__(self, params: PlantParams, fidelity: str = 'seed', lam=(20.0, 20.0),
                 coulomb_velocity: float = 1e-3):
        self.params = params
        self.fidelity = fidelity
        self.retune(lam)
        self._step = make_stepper(params, fidelity, 'none', coulomb_velocity)
        self._static = static_reporter(params) if fidelity == 'seed' else None
        # The model's own partial derivatives of the outputs' second derivatives.
        self._derivs = make_output_derivatives(params, fidelity, True, partials=True)
        self.reset()

    def retune(self, lam) -> None:
        """New error poles (pitch, yaw) from the next update on; the estimate carries on."""
        lam = tuple(float(v) for v in lam)
        if min(lam) <= 0:
            raise ValueError('observer poles must be positive')
        self.lam = lam
        self._gains_h = None        # the injection gains are computed again

    def reset(self) -> None:
        """The estimate to zero; the next update initializes from its angles."""
        self.x = (0.0,) * 7
        self.initialized = False
        self._gains_h = None        # the step the cached injection gains were computed for

    def initialize(self, psi: float, phi: float, x0=None) -> None:
        """Start from the first measurement: angles measured, rates and rotor states at rest."""
        base = tuple(x0) if x0 is not None else (0.0,) * 7
        self.x = (psi, base[1], phi, base[3], base[4], base[5], base[6])
        self.initialized = True

    def update(self, psi_m: float, phi_m: float, u_prev, h: float) -> tuple:
        """Predict over the last period with ``u_prev``, correct with the angles; return x."""
        if not self.initialized:
            self.initialize(psi_m, phi_m)
            return self.x
        x = self._step(self.x, u_prev[0], u_prev[1], ZERO_D, h)
        if self._static is not None:
            x = self._static(x)
        self.x = self._correct(x, psi_m - x[0], phi_m - x[2], h)
        return self.x

    def _correct(self, x, e1: float, e2: float, h: float) -> tuple:
        psi, dpsi, phi, dphi, tau1, tau2, mr = x
        if h != self._gains_h:
            self._gains_h = h
            self._gains_both = self._gains(self.lam[0], h) + self._gains(self.lam[1], h)
        l1p, l2p, l3p, l1y, l2y, l3y = self._gains_both
        # d f_psi / d(psi, psi', tau1) and d f_phi / d(phi', tau2), from the model
        d1_psi, d1_dpsi, d1_tau, d2_dphi, d2_tau = self._derivs(x)[7:]
        # Injection in xi coordinates, mapped back through the inverse Jacobian.
        a1, a2, a3 = l1p * e1, l2p * e1, l3p * e1
        b1, b2, b3 = l1y * e2, l2y * e2, l3y * e2
        return (psi + a1, dpsi + a2, phi + b1, dphi + b2,
                tau1 + (a3 - d1_psi * a1 - d1_dpsi * a2) / d1_tau,
                tau2 + (b3 - d2_dphi * b2) / d2_tau, mr)

    @staticmethod
    def _gains(lam: float, h: float) -> tuple:
        """Discrete injection gains for poles at -lam: the continuous (3 lam, 3 lam^2, lam^3)
        integrated over one step, with the angle gain kept below 1 (a pure correction)."""
        l1 = min(3.0 * lam * h, 0.9)
        return l1, 3.0 * lam * lam * h, lam ** 3 * h
