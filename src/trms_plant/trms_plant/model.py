"""The corrected TRMS model's forms for running it, and the plant core that integrates it.

The equations themselves are :mod:`trms_plant.dynamics` (written once there): this module
specialises them for a parameter set (:func:`make_rhs`, :func:`make_stepper`: one run's RK4 step
compiled from the same definition, ``_kernels.c`` with the generated ``_dynamics.h``; a batch's
over numpy arrays, or compiled over vector lanes for identification, :func:`simulate_batch`,
``_batch.c`` with the generated ``_lanes.h``), integrates them with RK4, and wraps them in the
plant core (:class:`TrmsPlant`: stops, encoders, noise, disturbances, a rig's imperfections).

The right-hand side runs on Python floats for one run, not numpy: on a 7-element state a numpy
expression costs more in call overhead than the arithmetic itself. The same definition runs a
batch of runs when the parameters and the state are numpy arrays of shape (N,)
(:mod:`trms_common.arith`, :mod:`trms_engines.batch`). ``TRMS_PURE_PYTHON=1`` keeps the Python
forms for one run too.
"""
from __future__ import annotations

import collections
import functools
import os
from typing import Callable, Sequence

import numpy as np

from trms_common.arith import (anything, ceil_at, clamp, finite_clamp, floor_at, functions,
                               select, sgn)

from . import codegen, dynamics
from .disturbances import DisturbanceSchedule
from .dynamics import CROSS_REACTION_STATIC, rhs_constants, thrust
from .params import PARAMETER_NAMES, PlantConfig, PlantParams

try:
    from ._kernels import OutputDerivatives, Rk4
except ImportError:             # not built (no C compiler where the package was built)
    OutputDerivatives = Rk4 = None
try:
    from ._batch import simulate_batch as _simulate_batch
except ImportError:             # not built (no C compiler, or a C library without libmvec)
    _simulate_batch = None

STATE_NAMES = ('pitch', 'pitch_rate', 'yaw', 'yaw_rate', 'tau1', 'tau2', 'cross_reaction')


def static_reporter(p: PlantParams) -> Callable:
    """``report(x)``: ``x`` with x[6] set to the seed fidelity's algebraic M_R,
    :func:`static_cross_reaction` with ``p``'s constants bound once (the state carries it for
    reporting; the seed model's right-hand side never reads it; the plant and the observer
    report every step)."""
    kr, a1, b1 = CROSS_REACTION_STATIC * p.Kc, p.a1, p.b1

    def report(x: tuple) -> tuple:
        return x[:6] + (kr * thrust(x[4], a1, b1),)

    return report


def actuator(u, offset: float, dead_zone: float):
    """The voltage that drives a rotor's motor (V) when ``u`` is applied: ``u + offset``
    through a dead zone of half-width ``dead_zone`` (nothing within it, the excess outside).

    A physical rig's imperfection that the model's equations lack: the plant core applies it
    to every applied voltage (:class:`TrmsPlant`) and identification fits it
    (:mod:`trms_analysis.identification`). Works on floats and on numpy arrays alike.
    """
    v = u + offset
    return v - clamp(v, dead_zone) if dead_zone > 0.0 else v


def actuator_inverse(v, offset: float, dead_zone: float):
    """The applied voltage that makes :func:`actuator` give the motor ``v`` (V): ``v`` moved out
    of the dead zone on its own side, less the offset (exact: ``actuator(actuator_inverse(v))
    == v``; at ``v == 0`` the voltage that cancels the offset). A controller compensates a
    rig's identified actuator with it (:class:`trms_control.laws.Controller`)."""
    return v + dead_zone * sgn(v) - offset if dead_zone > 0.0 else v - offset


def make_rhs(p: PlantParams, fidelity: str = 'seed', locked: str = 'none',
             coulomb_velocity: float = 1e-3) -> Callable:
    """Return ``rhs(x, u1, u2, d) -> dx`` (tuples of floats) specialised for ``p``.

    Parameters
    ----------
    p : PlantParams
        Physical parameters.
    fidelity : {'seed', 'full'}
        Model fidelity.
    locked : {'none', 'pitch', 'yaw'}
        Axis held fixed (its acceleration and rate derivative are zero).
    coulomb_velocity : float
        Regularisation velocity of Coulomb friction (rad/s), full fidelity only.
    """
    # rhs(x, u1, u2, d) -> dx (tuples of floats, or of arrays for a batch): generated from
    # dynamics.rhs for the variant, with numpy's functions for a batch, math's for one run
    return codegen.python_rhs(rhs_constants(p, fidelity, locked, coulomb_velocity),
                              functions(p.I1))


def compiled_kernels_available() -> bool:
    """Whether one run's kernels can be the compiled ones: this package's RK4 step and output
    derivatives, the controller's period (``trms_control._kernels``), where they are built and
    not turned off by ``TRMS_PURE_PYTHON=1``."""
    return Rk4 is not None and os.environ.get('TRMS_PURE_PYTHON', '') in ('', '0')


def make_stepper(p: PlantParams, fidelity: str = 'seed', locked: str = 'none',
                 coulomb_velocity: float = 1e-3, compiled: bool | None = None) -> Callable:
    """Return ``step(x, u1, u2, d, h) -> x``: one RK4 step of :func:`make_rhs`'s model
    (:func:`rk4_step`). For one run (float parameters) the compiled twin when it is available
    (``compiled``: None, as :func:`compiled_kernels_available` says; False: Python's), the same
    bits in a tenth of the time; for a batch (array parameters), always Python's."""
    if compiled is None:
        compiled = compiled_kernels_available()
    if compiled and p.I1.__class__ is not np.ndarray:
        if Rk4 is None:
            raise RuntimeError('trms_plant._kernels is not built (no C compiler where the package '
                               'was installed)')
        return Rk4(**rhs_constants(p, fidelity, locked, coulomb_velocity)).step
    return functools.partial(rk4_step, make_rhs(p, fidelity, locked, coulomb_velocity))


def simulate_batch(p: PlantParams, fidelity: str, coulomb_velocity: float, x0, v1, v2,
                   h: float, threads: int = 2, final: np.ndarray | None = None,
                   rows: np.ndarray | None = None) -> np.ndarray:
    """B independent runs of J RK4 steps of ``h`` seconds, no axis locked and no disturbance:
    ``p``'s parameters arrays of B (one run each), ``x0`` the 7 states' arrays of B, ``v1`` and
    ``v2`` (U, J) voltage sequences held over each step, run b driven by row ``rows[b]`` of
    both (``rows`` (B,) integers; default: row b, U = B); the pitch and the yaw after each step,
    (B, J, 2), and, given ``final`` (7, B), the runs' last states written there. The compiled
    kernel where it is built (``_batch.c``: the generated rhs over vector lanes, sin, cos and
    tanh the C library's vector forms; the runs split over ``threads``, which it runs without
    the interpreter lock; each run's result independent of the batch around it), else the
    numpy batch form of :func:`make_rhs` with :func:`rk4_step`: the same equations, to rounding
    (numpy's and the C library's vector sin, cos and tanh may differ in the last bits)."""
    k = rhs_constants(p, fidelity, 'none', coulomb_velocity)
    v1, v2 = np.ascontiguousarray(v1, float), np.ascontiguousarray(v2, float)
    U, J = v1.shape
    B = U if rows is None else len(rows)
    rows = np.arange(U, dtype=np.int64) if rows is None else np.ascontiguousarray(rows, np.int64)
    if len(rows) != B or v2.shape != v1.shape or (B and not 0 <= rows.min() <= rows.max() < U):
        raise ValueError(f'simulate_batch: {B} runs, rows {rows.min(initial=0)}..'
                         f'{rows.max(initial=0)}, voltages {v1.shape} and {v2.shape}')
    x = np.stack([np.broadcast_to(np.asarray(v, float), (B,)) for v in x0])     # a copy
    out = np.empty((B, J, 2))
    if B == 0:
        return out
    if _simulate_batch is None or not compiled_kernels_available():
        rhs = make_rhs(p, fidelity, 'none', coulomb_velocity)
        s, d = tuple(x), (0.0, 0.0, 0.0, 0.0)
        u1, u2 = v1[rows].T, v2[rows].T
        for j in range(J):
            s = rk4_step(rhs, s, u1[j], u2[j], d, h)
            out[:, j, 0], out[:, j, 1] = s[0], s[2]
        x = np.stack([np.broadcast_to(np.asarray(v, float), (B,)) for v in s])
    else:
        variant = sum(1 << i for i, n in enumerate(dynamics.RHS_FLAGS) if k[n])
        consts = np.stack([np.broadcast_to(np.asarray(k[n], float), (B,))
                           for n in dynamics.RHS_CONSTANTS])
        edges = np.linspace(0, B, max(1, min(threads, B)) + 1).astype(int)

        def run(i):
            _simulate_batch(consts, variant, x, v1, v2, rows, h, out, B, J, U, int(edges[i]),
                            int(edges[i + 1]))
        if len(edges) == 2:
            run(0)
        else:
            list(_pool(len(edges) - 1).map(run, range(len(edges) - 1)))
    if final is not None:
        final[...] = x
    return out


_POOLS: dict = {}


def _pool(n: int):
    """The threads (``n`` of them, started once) that share a batch's runs."""
    if n not in _POOLS:
        from concurrent.futures import ThreadPoolExecutor
        _POOLS[n] = ThreadPoolExecutor(n, thread_name_prefix='trms-batch')
    return _POOLS[n]


def derivatives(t: float, x, u, params: PlantParams, *, fidelity: str = 'seed',
                locked: str = 'none', coulomb_velocity: float = 1e-3, d=(0.0,) * 4) -> np.ndarray:
    """Model right-hand side as ``f(t, x, u, params) -> dx`` over numpy arrays.

    The convenient (slow) entry point, for ``scipy.integrate.solve_ivp`` and analysis; the plant
    core uses :func:`make_stepper`.
    """
    rhs = make_rhs(params, fidelity, locked, coulomb_velocity)
    return np.asarray(rhs(tuple(float(v) for v in x), float(u[0]), float(u[1]), d))


def rk4_step(rhs: Callable, x: tuple, u1: float, u2: float, d: tuple, h: float) -> tuple:
    """One classical Runge-Kutta step of size ``h`` with inputs held constant.

    Written out for the 7 states: the generic zip-and-comprehension form cost a third of the
    plant's step.
    """
    x0, x1, x2, x3, x4, x5, x6 = x
    h2 = 0.5 * h
    a0, a1, a2, a3, a4, a5, a6 = rhs(x, u1, u2, d)
    b0, b1, b2, b3, b4, b5, b6 = rhs((x0 + h2 * a0, x1 + h2 * a1, x2 + h2 * a2, x3 + h2 * a3,
                                      x4 + h2 * a4, x5 + h2 * a5, x6 + h2 * a6), u1, u2, d)
    c0, c1, c2, c3, c4, c5, c6 = rhs((x0 + h2 * b0, x1 + h2 * b1, x2 + h2 * b2, x3 + h2 * b3,
                                      x4 + h2 * b4, x5 + h2 * b5, x6 + h2 * b6), u1, u2, d)
    e0, e1, e2, e3, e4, e5, e6 = rhs((x0 + h * c0, x1 + h * c1, x2 + h * c2, x3 + h * c3,
                                      x4 + h * c4, x5 + h * c5, x6 + h * c6), u1, u2, d)
    h6 = h / 6.0
    return (x0 + h6 * (a0 + 2.0 * (b0 + c0) + e0), x1 + h6 * (a1 + 2.0 * (b1 + c1) + e1),
            x2 + h6 * (a2 + 2.0 * (b2 + c2) + e2), x3 + h6 * (a3 + 2.0 * (b3 + c3) + e3),
            x4 + h6 * (a4 + 2.0 * (b4 + c4) + e4), x5 + h6 * (a5 + 2.0 * (b5 + c5) + e5),
            x6 + h6 * (a6 + 2.0 * (b6 + c6) + e6))


def quantized(psi, phi, q: float) -> tuple:
    """The encoder's reading of the angles: the nearest multiple of ``q`` (0: as they are)."""
    if q <= 0.0:
        return psi, phi
    if psi.__class__ is np.ndarray:
        return np.rint(psi / q) * q, np.rint(phi / q) * q       # half to even, as round()
    return round(psi / q) * q, round(phi / q) * q


class TrmsPlant:
    """The TRMS plant core: model, stops, encoder model, disturbances, seeded randomness.

    Gymnasium-like: :meth:`reset` then :meth:`step` repeatedly; :meth:`measure` samples the
    encoders. Time and step size are arguments, not hidden state, so the same object serves the
    lockstep node, the realtime node and the in-process engine.

    Parameters
    ----------
    config : PlantConfig
        Model, limits, sensor, disturbances.
    rng : numpy.random.Generator, optional
        Source of every random draw (noise, gusts, random perturbation). Default: seed 0.
    """

    def __init__(self, config: PlantConfig, rng: np.random.Generator | None = None):
        self.config = config
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._schedule = DisturbanceSchedule(config.disturbances)
        self.reset()

    # -- life cycle ---------------------------------------------------------------------------
    def reset(self, x0: Sequence[float] | None = None,
              rng: np.random.Generator | None = None) -> tuple:
        """Return to the initial state (or ``x0``); optionally replace the generator.

        Returns the state. Sampling the encoders is left to the caller (:meth:`measure`), so
        that every random draw is one the caller asked for.
        """
        if rng is not None:
            self.rng = rng
        cfg = self.config
        params = cfg.params
        if cfg.perturbation_random > 0.0:
            r = cfg.perturbation_random
            draws = self.rng.uniform(-r, r, size=len(PARAMETER_NAMES))
            params = params.perturbed({n: float(v) for n, v in zip(PARAMETER_NAMES, draws)
                                       if getattr(params, n) != 0.0})
        self.params = params
        self._step = make_stepper(params, cfg.fidelity, cfg.locked, cfg.coulomb_velocity)
        self._static = static_reporter(params) if cfg.fidelity == 'seed' else None
        x = tuple(float(v) for v in (cfg.initial_state if x0 is None else x0))
        if len(x) == 6:
            x = x + (0.0,)
        if cfg.locked == 'pitch':
            x = (x[0], 0.0) + x[2:]
        elif cfg.locked == 'yaw':
            x = x[:3] + (0.0,) + x[4:]
        self.x = self._report_static(x)
        self._schedule.reset()
        self._noise = []
        self.stop_hits = 0
        # the voltages on their way to the motors: input_delay periods of them, 0 V at first
        self._pipe = collections.deque([(0.0, 0.0)] * cfg.input_delay)
        # decided once: the step and the sampling are the 1 kHz path
        self._imperfect = cfg.imperfect_actuator
        self._zero = cfg.encoder_offset if any(cfg.encoder_offset) else None
        return self.x

    # -- stepping -----------------------------------------------------------------------------
    def step(self, t: float, dt: float, u1: float, u2: float) -> tuple:
        """Integrate from ``t`` to ``t + dt`` with voltages held (zero-order hold).

        The voltages are clamped to +-u_max here too, and a non-finite voltage is replaced by 0:
        whatever the caller does, nothing else reaches the dynamics.

        Returns the new state tuple.
        """
        um = self.config.u_max
        u1, u2 = finite_clamp(u1, um), finite_clamp(u2, um)
        if self._imperfect:
            u1, u2 = self._motor_voltages(u1, u2)
        d = self._schedule.evaluate(t, dt, self.rng)
        step = self._step
        n = self.config.substeps
        if n == 1:
            x = step(self.x, u1, u2, d, dt)
        else:
            x = self.x
            h = dt / n
            for _ in range(n):
                x = step(x, u1, u2, d, h)
        x = self._apply_stops(x)
        if self._static is not None:
            x = self._static(x)
        self.x = x
        return x

    def _motor_voltages(self, u1, u2) -> tuple:
        """The applied voltages as the motors get them: ``input_delay`` periods late, then
        through :func:`actuator` (offset and dead zone)."""
        cfg = self.config
        if cfg.input_delay:
            self._pipe.append((u1, u2))
            u1, u2 = self._pipe.popleft()
        (o1, o2), (z1, z2) = cfg.voltage_offset, cfg.dead_zone
        return actuator(u1, o1, z1), actuator(u2, o2, z2)

    def _apply_stops(self, x: tuple) -> tuple:
        psi, dpsi, phi, dphi = x[0], x[1], x[2], x[3]
        ps, ys = self.config.pitch_stops, self.config.yaw_stops
        if psi.__class__ is float and ps.low <= psi <= ps.high and ys.low <= phi <= ys.high:
            return x                # one run, within the stops: the usual case
        hi1, lo1, hi2, lo2 = psi > ps.high, psi < ps.low, phi > ys.high, phi < ys.low
        hit = hi1 | lo1 | hi2 | lo2
        if not anything(hit):
            return x
        self.stop_hits = self.stop_hits + hit       # per run, in a batch
        # At a stop the angle is held there and the rate into the stop zeroed.
        psi, dpsi = (select(hi1, ps.high, select(lo1, ps.low, psi)),
                     select(hi1, ceil_at(dpsi, 0.0), select(lo1, floor_at(dpsi, 0.0), dpsi)))
        phi, dphi = (select(hi2, ys.high, select(lo2, ys.low, phi)),
                     select(hi2, ceil_at(dphi, 0.0), select(lo2, floor_at(dphi, 0.0), dphi)))
        return (psi, dpsi, phi, dphi) + x[4:]

    def _report_static(self, x: tuple) -> tuple:
        """In seed fidelity M_R is algebraic; keep x[6] equal to it for reporting."""
        return x if self._static is None else self._static(x)

    # -- sensing ------------------------------------------------------------------------------
    def measure(self) -> tuple:
        """Encoder reading (psi, phi) of the current state: the encoders' zero offsets and
        noise (if any) added, then quantization."""
        s = self.config.sensor
        psi, phi = self.x[0], self.x[2]
        if self._zero is not None:
            psi, phi = psi + self._zero[0], phi + self._zero[1]
        if s.noise_std > 0.0:
            if not self._noise:
                # Drawn in blocks: one generator call per 512 samples instead of one per sample.
                self._noise = (s.noise_std * self.rng.standard_normal(1024)).tolist()[::-1]
            psi += self._noise.pop()
            phi += self._noise.pop()
        return quantized(psi, phi, s.quantum)

    @property
    def state(self) -> np.ndarray:
        """Copy of the state as a numpy array (order :data:`STATE_NAMES`)."""
        return np.array(self.x)
