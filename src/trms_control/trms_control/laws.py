"""Sliding-mode control laws for the feedback-linearized TRMS, as surface x reaching law.

Per axis the error coordinates are E = (z, e, e', e''): ``e = y - y_d``, ``e' = y' - y_d'``,
``e'' = y''(x) - y_d''`` with y'' from the model at the (estimated) state, and ``z`` the integral
of e. Each sliding law picks ``v``, the wanted e''', as

    v = -drift(E) + r(s),    s = surface(E)

where ``drift`` is the part of s' that does not contain e''' (so that s' = e''' + drift), and
``r`` the reaching law. The controller then inverts the model (trms_plant.linearization):

    u1 = (y1_d''' + v1 - F1) / g11
    u2 = (y2_d''' + v2 - F2 - g21 u1) / g22

so that, where the model is right, s' = r(s). docs/control.md derives it and says where this
departs from the paper's printed equations.

Surfaces (``e''`` has unit coefficient):

- linear:   s = e'' + c2 e' + c1 e
- integral: s = e'' + a2 e' + a1 e + a0 z
- terminal: s = e'' + c2 e' + c1 e + beta sig^gamma(e), 0 < gamma < 1, made nonsingular by a
  C1 cubic inside |e| < eps (the derivative gamma |e|^(gamma-1) e' of sig^gamma is unbounded at 0)

Reaching laws: ``sign`` r = -k sgn s; ``smooth`` r = -eta sat(s/phi) - zeta s (phi = 0 is the
pure sign); ``super_twisting`` r = -alpha |s|^(1/2) sgn s + w, w' = -beta sgn s.

Laws: smc = linear + sign; ismc = integral + smooth; tsmc = terminal + smooth (phi may be 0);
sta = linear + super_twisting. SMC, TSMC and STA take an optional integral term ``c0 z`` (gain
``c0``, default 0: the paper's form): it removes the steady offset a model mismatch leaves on
their surfaces (docs/control.md section 9); SMC's and STA's surface is then the integral one.
A model-free PID is refused (:data:`REFUSED` says why).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from trms_common.arith import clamp
from trms_common.config import ConfigError, as_float, check_keys
from trms_common.parameters import Param
from trms_plant.linearization import make_output_derivatives
from trms_plant.model import actuator_inverse, compiled_kernels_available
from trms_plant.params import PlantParams

from .sliding import (REACHING_KINDS, SURFACE_KINDS, IntegralSurface, LinearSurface,
                      SignReaching, SlidingAxis, SmoothReaching, SuperTwisting, TerminalSurface,
                      has_integral)

try:
    from ._kernels import GainNotFloat, SlidingModeLaw
except ImportError:             # not built (no C compiler where the package was built)
    GainNotFloat, SlidingModeLaw = TypeError, None

LAWS = ('smc', 'ismc', 'tsmc', 'sta')
# Laws a lab may look for that the controller does not offer, and why (docs/control.md).
REFUSED = {
    'pid': 'a model-free PID cannot meet the control bounds on the TRMS: the pitch rotor\'s '
           '2 s lag sits in front of an almost undamped pendulum (2.7 rad/s), where the '
           'derivative of the error adds too little phase; none of 228 gain sets on case 4.3 '
           'settled the pitch in under 8.7 s (docs/control.md). Use smc, ismc, tsmc or sta',
}
AXES = ('pitch', 'yaw')
DECOUPLING = ('cancel', 'disturbance')

# Gain names per law, with (minimum, strict) bounds. Values come from config/controllers/.
GAINS = {
    'smc': {'c1': (0.0, True), 'c2': (0.0, True), 'k': (0.0, False), 'c0': (0.0, False)},
    'ismc': {'a0': (0.0, True), 'a1': (0.0, True), 'a2': (0.0, True), 'eta': (0.0, False),
             'zeta': (0.0, False), 'boundary': (0.0, False)},
    'tsmc': {'c1': (0.0, True), 'c2': (0.0, True), 'beta': (0.0, False), 'gamma': (0.0, True),
             'eps': (0.0, True), 'k': (0.0, False), 'zeta': (0.0, False),
             'boundary': (0.0, False), 'c0': (0.0, False)},
    'sta': {'c1': (0.0, True), 'c2': (0.0, True), 'alpha': (0.0, True), 'beta': (0.0, True),
            'c0': (0.0, False)},
}


# Gains a gain file may leave out, and their value then: c0, the integral term that SMC, TSMC
# and STA may add to their surface (0: the paper's form; docs/control.md section 9).
OPTIONAL_GAINS = {'c0': 0.0}


def check_law(law: str, where: str = 'law') -> str:
    """``law`` if the controller offers it; else ConfigError (with the reason for a refused
    law)."""
    return Param(where, LAWS[0], 'control law', choices=LAWS, refused=REFUSED).check(law)


def validate_gains(law: str, gains: Mapping[str, Any], where: str) -> dict:
    """Check one axis's gains for ``law``; returns a dict of floats."""
    check_law(law)
    if not isinstance(gains, Mapping):
        raise ConfigError(f'{where}: expected a mapping of gains')
    check_keys(gains, GAINS[law], where)
    missing = [g for g in GAINS[law] if g not in gains and g not in OPTIONAL_GAINS]
    if missing:
        raise ConfigError(f'{where}: missing gain(s) {", ".join(missing)}')
    return {g: as_float(gains.get(g, OPTIONAL_GAINS.get(g)), f'{where}.{g}', minimum=lo,
                        strict_min=strict)
            for g, (lo, strict) in GAINS[law].items()}


def make_axis(law: str, gains: Mapping[str, Any], where: str):
    """One axis's :class:`~trms_control.sliding.SlidingAxis` of ``law`` from its gains,
    checked (ConfigError naming ``where``)."""
    return build_axis(law, validate_gains(law, gains, where))


def build_axis(law: str, g: Mapping[str, Any]):
    """One axis of ``law`` from checked gains (:func:`validate_gains`); a batch gives arrays,
    one element per run, each run's gains checked."""
    if law in ('smc', 'sta'):
        reaching = (SignReaching(g['k']) if law == 'smc' else SuperTwisting(g['alpha'], g['beta']))
        if has_integral(g['c0']):
            return SlidingAxis(IntegralSurface(g['c0'], g['c1'], g['c2'], law), reaching)
        return SlidingAxis(LinearSurface(g['c1'], g['c2']), reaching)
    if law == 'ismc':
        return SlidingAxis(IntegralSurface(g['a0'], g['a1'], g['a2']),
                           SmoothReaching(g['eta'], g['zeta'], g['boundary']))
    return SlidingAxis(TerminalSurface(g['c1'], g['c2'], g['beta'], g['gamma'], g['eps'],
                                       g['c0']),
                       SmoothReaching(g['k'], g['zeta'], g['boundary']))


@dataclass
class ControllerConfig:
    """What the controller needs: law, gain sets, model, limits.

    ``gains`` maps law -> axis -> gain -> value (the ``config/controllers/*.yaml`` content).
    Built by :func:`trms_control.params.controller_config`, which fills what a scenario
    omits from the node's declarations (:mod:`trms_control.node_parameters`).
    ``dead_zone`` and ``voltage_offset`` (V, main and tail rotor) are the rig's actuator
    that the output compensates (zeros: none).
    """

    law: str
    gains: dict
    params: PlantParams
    model_fidelity: str
    decoupling: str
    u_max: float
    bumpless_tau: float
    dead_zone: tuple
    voltage_offset: tuple

    def __post_init__(self):
        # the scalar settings are checked by their declarations; the gain sets here
        if self.law not in self.gains:
            raise ConfigError(f'law {self.law}: no gain set loaded (config/controllers/'
                              f'{self.law}.yaml)')
        for law, axes in self.gains.items():
            check_law(law, f'gain set {law!r}')
            check_keys(axes, AXES, law)
            for a in AXES:
                make_axis(law, axes.get(a, {}), f'{law}.{a}')


class Controller:
    """Both axes: error coordinates, the law in force, model inversion, clamp, bumpless switch.

    ``update(t, dt, x, ref)`` returns (u1, u2) for the state estimate ``x`` (7 values, as the
    plant's) and ``ref`` = ((psi_d, d1, d2, d3), (phi_d, d1, d2, d3)).

    The law's output is the voltage each motor should see; where the configuration gives a
    dead zone or a voltage offset of the rig's actuator, the command returned (and sent) is
    the voltage that makes the motor see it (:func:`trms_plant.model.actuator_inverse`),
    clamped again to ``u_max``; the law's own states, its anti-windup and a bumpless switch
    work on the motor voltage (:attr:`u`).
    """

    STATE_LABELS = tuple(f'{q}_{a}' for a in AXES for q in
                         ('s', 'drift', 'reach', 'integral', 'u_eq', 'u_sw', 'bumpless'))

    def __init__(self, config: ControllerConfig, axes: list | None = None):
        self.config = config
        self.law = config.law
        # ``axes``: built elsewhere from checked gains (a batch's, one element per run)
        self.axes = axes if axes is not None else self._make(config.law)
        self._derivs_key = (None, None, None)
        # One run's period has a compiled twin (trms_control/_kernels.c): the same bits, the
        # same state in these objects; built for the axes and limits in force (a switch gives
        # new axes, so a new one), never for a batch (arrays), not with TRMS_PURE_PYTHON=1.
        self._compiled = (SlidingModeLaw is not None and compiled_kernels_available()
                          and isinstance(config.params.I1, float))
        self._law_key = None
        self._compensate = any(config.dead_zone) or any(config.voltage_offset)
        self.reset()

    def _make(self, law: str) -> list:
        return [make_axis(law, self.config.gains[law][a], f'{law}.{a}') for a in AXES]

    def reset(self) -> None:
        """Both axes' states, the last command, the bumpless offset and the parts of u to
        zero."""
        for ax in self.axes:
            ax.reset()
        self.u = (0.0, 0.0)
        self.offset = [0.0, 0.0]
        self.u_eq = [0.0, 0.0]
        self.u_sw = [0.0, 0.0]

    # -- the 1 kHz step --------------------------------------------------------------------------
    def _model(self):
        """The model terms' function, specialised once per parameter set and design choice."""
        cfg = self.config
        key = self._derivs_key
        if key[0] is not cfg.params or key[1] != cfg.model_fidelity or key[2] != cfg.decoupling:
            self._derivs = make_output_derivatives(cfg.params, cfg.model_fidelity,
                                                   cfg.decoupling == 'cancel')
            self._derivs_key = (cfg.params, cfg.model_fidelity, cfg.decoupling)
        return self._derivs

    def _terms(self, x, ref):
        y1dd, y2dd, F1, F2, g11, g21, g22 = self._model()(x)
        (r1, r1d, r1dd, r1ddd), (r2, r2d, r2dd, r2ddd) = ref
        E = ((x[0] - r1, x[1] - r1d, y1dd - r1dd), (x[2] - r2, x[3] - r2d, y2dd - r2dd))
        return E, (F1, F2, g11, g21, g22), (r1ddd, r2ddd)

    def _raw(self, E, model, yddd):
        """Unclamped law output per axis (before the bumpless offset)."""
        F1, F2, g11, g21, g22 = model
        a1, a2 = self.axes
        um = self.config.u_max
        v1 = a1.v(*E[0])
        u1 = (yddd[0] + v1 - F1) / g11
        self.u_eq[0] = (yddd[0] - a1.drift - F1) / g11
        self.u_sw[0] = a1.r / g11
        # Yaw cancels the cross-reaction of the continuous part of u1 only: a discontinuous
        # switching term chatters far above the yaw loop's bandwidth and averages out there,
        # while cancelling it would need more than u_max on u2 (docs/control.md).
        u1_cross = u1 + self.offset[0]
        if not a1.reaching.continuous:
            u1_cross -= self.u_sw[0]
        u1_cross = clamp(u1_cross, um)
        v2 = a2.v(*E[1])
        u2 = (yddd[1] + v2 - F2 - g21 * u1_cross) / g22
        self.u_eq[1] = (yddd[1] - a2.drift - F2 - g21 * u1_cross) / g22
        self.u_sw[1] = a2.r / g22
        return u1, u2

    def update(self, t: float, dt: float, x, ref) -> tuple:
        """The command (u1, u2) in V at time ``t`` (s) for the state ``x`` and the reference
        ``ref``; the laws' states advance by ``dt`` seconds."""
        u = self._update(dt, x, ref)
        return self._command(u) if self._compensate else u

    def _command(self, u) -> tuple:
        """The command that makes the rig's actuator give the motors ``u``, clamped."""
        cfg, um = self.config, self.config.u_max
        return tuple(clamp(actuator_inverse(u[i], cfg.voltage_offset[i], cfg.dead_zone[i]), um)
                     for i in (0, 1))

    def _update(self, dt: float, x, ref) -> tuple:
        if self._compiled:
            law = self._compiled_law()
            if law is not None:
                return law.update(self, dt, x, ref)
        E, model, yddd = self._terms(x, ref)
        u1, u2 = self._raw(E, model, yddd)
        um = self.config.u_max
        off = self.offset
        w1, w2 = u1 + off[0], u2 + off[1]
        c1, c2 = clamp(w1, um), clamp(w2, um)
        a1, a2 = self.axes
        a1.advance(E[0][0], dt, w1 != c1)    # saturated: the integral holds (anti-windup)
        a2.advance(E[1][0], dt, w2 != c2)
        if off[0] or off[1]:
            decay = math.exp(-dt / self.config.bumpless_tau)
            self.offset = [o * decay for o in self.offset]
            if abs(self.offset[0]) < 1e-12 and abs(self.offset[1]) < 1e-12:
                self.offset = [0.0, 0.0]
        self.u = (c1, c2)
        return self.u

    def _compiled_law(self):
        """The compiled twin of :meth:`update` for the axes, model and limits in force (None
        where it does not apply: axes of other classes than this module's, gains that are not
        floats)."""
        derivs = self._model()
        a1, a2 = self.axes
        cfg = self.config
        key = self._law_key
        if (key is None or key[0] is not a1 or key[1] is not a2 or key[2] is not derivs
                or key[3] != cfg.u_max or key[4] != cfg.bumpless_tau):
            kinds = tuple(k for ax in (a1, a2)
                          for k in (SURFACE_KINDS.get(ax.surface.__class__),
                                    REACHING_KINDS.get(ax.reaching.__class__)))
            self._law = None
            if None not in kinds:
                try:
                    self._law = SlidingModeLaw(terms=derivs, axes=(a1, a2), kinds=kinds,
                                               u_max=cfg.u_max, bumpless_tau=cfg.bumpless_tau)
                except GainNotFloat:    # axes built by hand (integer gains): Python's
                    pass
            self._law_key = (a1, a2, derivs, cfg.u_max, cfg.bumpless_tau)
        return self._law

    # -- switching ------------------------------------------------------------------------------
    def switch(self, law: str, x, ref, gains: dict | None = None) -> None:
        """Change law (and/or gains) without a bump.

        The new law's states (integral, super-twisting w) are set so that its
        output at (x, ref) equals the last command; what remains (laws without such a state)
        goes into an offset that decays with ``bumpless_tau``. Raises ConfigError (and changes
        nothing) if the law or its gains are invalid.
        """
        cfg = self.config
        new_gains = dict(cfg.gains)
        if gains is not None:
            new_gains[law] = gains
        check_law(law)
        if law not in new_gains:
            raise ConfigError(f'law {law}: no gain set loaded')
        axes = [make_axis(law, new_gains[law].get(a, {}), f'{law}.{a}') for a in AXES]
        u_prev = self.u
        old = (self.axes, self.law, cfg.gains)
        self.axes, self.law, cfg.gains = axes, law, new_gains
        cfg.law = law
        try:
            E, model, yddd = self._terms(x, ref)
            F1, F2, g11, g21, g22 = model
            # Pitch first (yaw's inversion uses the applied u1).
            self.offset = [0.0, 0.0]
            targets = (u_prev[0] * g11 - yddd[0] + F1,
                       u_prev[1] * g22 - yddd[1] + F2 + g21 * u_prev[0])
            for i, ax in enumerate(axes):
                ax.absorb(*E[i], targets[i])
            # Offsets in order: yaw's cross-reaction term sees pitch's offset.
            u1, _ = self._raw(E, model, yddd)
            self.offset[0] = u_prev[0] - u1
            _, u2 = self._raw(E, model, yddd)
            self.offset[1] = u_prev[1] - u2
        except Exception:
            self.axes, self.law, cfg.gains = old
            cfg.law = self.law
            raise

    def state_values(self) -> tuple:
        """The values of :attr:`STATE_LABELS` (one tuple: the engine records it every period)."""
        a1, a2 = self.axes
        ue, us, off = self.u_eq, self.u_sw, self.offset
        # per axis: its surface, drift, reaching term, integral; then u_eq, u_sw, offset
        return (a1.s, a1.drift, a1.r, a1.z, ue[0], us[0], off[0],
                a2.s, a2.drift, a2.r, a2.z, ue[1], us[1], off[1])
