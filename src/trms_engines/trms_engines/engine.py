"""The in-process engine: the graph's core objects wired in one loop, no ROS.

Per period k, in the order the graph runs them (so that a lockstep graph run reproduces it):

1. the plant's state x_k and measurement y_k (sampled after the previous step);
2. the reference at t_k and t_k + dt -> y_d, y_d', y_d'', y_d''';
3. the state the controller sees: the truth, or the estimator's estimate from y_k and the
   voltage applied over the previous period;
   then the controller's command;
4. the safety supervisor's applied voltage (clamp, NaN/Inf, watchdog, envelope);
5. the plant steps over [t_k, t_k+1) with the applied voltage held.

Time is ``t_k = (k * period_ns) * 1e-9``, exactly as the nodes compute it from stamps.
"""
from __future__ import annotations

import gc
import math
import struct
from dataclasses import dataclass

import numpy as np

from trms_common.sources import is_estimated
from trms_control.laws import Controller
from trms_control.reference import controller_reference
from trms_estimation.estimator import Estimator
from trms_plant.model import TrmsPlant
from trms_interface.faults import with_encoder_faults
from trms_interface.safety import SafetySupervisor

from trms_control.excitation import Excitation
from trms_control.reference import Reference

from .run_config import RunConfig


@dataclass
class RunResult:
    """Arrays of one run, one row per period. Shapes: (n,), (n, 2), (n, 7), (n, 2, 4)."""

    t: np.ndarray
    measurement: np.ndarray
    truth: np.ndarray
    reference: np.ndarray
    command: np.ndarray
    applied: np.ndarray
    controller_state: np.ndarray
    state_labels: tuple
    law: list
    estimate: np.ndarray | None = None      # (n, 7), None when the controller used the truth

    def error(self, axis: int) -> np.ndarray:
        """Tracking error of the true angle (axis 0 pitch, 1 yaw)."""
        return self.truth[:, 2 * axis] - self.reference[:, axis, 0]

    def run_data(self, period_ns: int, info=None):
        """The run as a :class:`~trms_analysis.rundata.RunData` (stamps k * ``period_ns``), the
        form a bag's run takes, so that both are analysed alike."""
        from trms_analysis.rundata import RunData
        stamps = np.arange(self.t.size, dtype=np.int64) * period_ns
        return RunData(stamps, self.measurement, self.reference[:, :, 0], self.command,
                       self.applied, self.truth, dict(info or {}), self.estimate)


class Engine:
    """Runs one run (:class:`~.run_config.RunConfig`) in process.

    ``hooks`` maps a sample index to a callable ``hook(engine, k)`` run before that period (used
    to switch laws mid-run in tests and tuning scripts).
    """

    def __init__(self, config: RunConfig):
        self.config = config
        plant = config.plant
        # the encoders' faults of the run, as the plant node applies them
        self.plant = with_encoder_faults(TrmsPlant(plant, np.random.default_rng(config.seed)),
                                         config.faults, plant.sensor.device_counts)
        self.reference = Reference(config.reference)
        # Open-loop runs have no controller: the command is the voltage profile.
        self.controller = (Controller(config.controller) if config.closed_loop
                           else OpenLoop(Excitation(config.open_loop)))
        self.safety = SafetySupervisor(config.safety)
        self.estimator = (Estimator(config.estimator)
                          if is_estimated(config.source) else None)
        self.period_ns = int(round(1e9 / config.rate_hz))
        self.dt = self.period_ns * 1e-9
        self._ref_cache = None

    def reset(self) -> None:
        """Every core back to its start: the plant (with the run's seed), reference,
        controller, safety and estimator."""
        self._ref_cache = None
        self.plant.reset(rng=np.random.default_rng(self.config.seed))
        self.reference.reset()
        self.controller.reset()
        self.safety.reset()
        if self.estimator is not None:
            self.estimator.reset()

    def reference_at(self, k: int) -> tuple:
        # The sample at t_(k+1) taken for step k is the one step k+1 needs first: keep it.
        """The controller's reference for step ``k``: the samples at t_k and t_(k+1), as the
        reference topic carries them (the later one kept for the next step)."""
        cached = self._ref_cache
        if cached is not None and cached[0] == k:
            now = cached[1]
        else:
            now = self.reference.sample(k * self.period_ns * 1e-9)
        nxt = self.reference.sample((k + 1) * self.period_ns * 1e-9)
        self._ref_cache = (k + 1, nxt)
        return controller_reference(now, nxt, self.dt)

    def run(self, steps: int | None = None, hooks: dict | None = None) -> RunResult:
        # The loop builds no reference cycles: the cyclic collector's passes over the tuples
        # it allocates would find nothing to free.
        """Run ``steps`` periods (default: the run's) and return the :class:`RunResult`;
        ``hooks`` are called at the steps they name."""
        was_enabled = gc.isenabled()
        gc.disable()
        try:
            return self._run(steps, hooks)
        finally:
            if was_enabled:
                gc.enable()

    def _run(self, steps, hooks) -> RunResult:
        n = self.config.steps if steps is None else steps
        hooks = hooks or {}
        self.reset()
        plant, ctrl, safety = self.plant, self.controller, self.safety
        dt = self.dt
        est = self.estimator
        open_loop = isinstance(ctrl, OpenLoop)
        # One row of doubles per period, packed by one call into a buffer the arrays are
        # then cut from. Python lists of floats (one extend per signal) cost less in the loop
        # but their conversion afterwards, a pointer chase through 30-odd scattered float
        # objects per row, took a sixth of the run; numpy row assignments and
        # array.array.extend cost more than the lists did.
        shapes = [(), (2,), (7,), (2, 4), (2,), (2,), (len(ctrl.STATE_LABELS),)]
        if est is not None:
            shapes.append((7,))
        widths = [math.prod(s) for s in shapes]
        row = struct.Struct(f'{sum(widths)}d')
        size, pack = row.size, row.pack_into
        buf = bytearray(size * n)
        laws = []
        y = plant.measure()
        a = (0.0, 0.0)
        law = None
        for k in range(n):
            if k in hooks:
                hooks[k](self, k)
            t = k * self.period_ns * 1e-9
            ref = self.reference_at(k)
            y_k = y
            if open_loop:
                ctrl.y = y
            x, xs, u, a, y = period(plant, est, ctrl, safety, t, dt, y, a, ref)
            if est is None:
                pack(buf, k * size, t, *y_k, *x, *ref[0], *ref[1], *u, *a,
                     *ctrl.state_values())
            else:
                pack(buf, k * size, t, *y_k, *x, *ref[0], *ref[1], *u, *a,
                     *ctrl.state_values(), *xs)
            if ctrl.law != law:
                law = ctrl.law
                laws.append((k, law))
        rows = np.frombuffer(buf, dtype=float).reshape(n, sum(widths))
        cols = np.split(rows, np.cumsum(widths)[:-1], axis=1)
        T, Y, X, R, U, A, S, *E = (np.ascontiguousarray(c).reshape((n,) + s)
                                   for c, s in zip(cols, shapes))
        E = E[0] if E else None
        return RunResult(T, Y, X, R, U, A, S, ctrl.STATE_LABELS, laws, E)


def period(plant, est, ctrl, safety, t: float, dt: float, y, a, ref) -> tuple:
    """One period k in the graph's order (the module docstring), from the measurement ``y``
    of x_k and the voltage ``a`` applied over the previous period: the state the controller
    sees, its command, the supervisor's applied voltage, the plant's step. Returns (x_k, that
    state, command, applied voltage, the measurement of x_k+1). The single engine and the
    batch engine (:mod:`trms_engines.batch`) both run it."""
    x = plant.x
    xs = x if est is None else est.update(y, a, dt)
    u = ctrl.update(t, dt, xs, ref)
    safety.command(t, u[0], u[1])
    safety.sample(t, y[0], y[1])
    a = safety.output(t, y[0], y[1])
    plant.step(t, dt, a[0], a[1])
    return x, xs, u, a, plant.measure()


class OpenLoop:
    """Stands in for the controller in open-loop runs: the voltage profile ``excitation``
    (:class:`~trms_control.excitation.Excitation`)."""

    STATE_LABELS = ()
    law = 'open_loop'

    def __init__(self, excitation: Excitation):
        self.excitation = excitation
        self.u = (0.0, 0.0)
        self.y = None           # the measured angles of the period (the engine sets them)

    def reset(self) -> None:
        """The last voltages to 0 and the excitation's state to its start."""
        self.u = (0.0, 0.0)
        self.excitation.reset()

    def update(self, t, dt, x, ref) -> tuple:
        """The open-loop voltages (V) at ``t`` (s), from the measured angles of the period
        where the profile asks for them (the yaw guard)."""
        self.u = self.excitation.voltage(t, self.y)
        return self.u

    def state_values(self) -> list:
        """No controller state to record (an empty row)."""
        return []


def run_once(config: RunConfig, **kw) -> RunResult:
    """Convenience: build an engine and run ``config`` once."""
    return Engine(config).run(**kw)
