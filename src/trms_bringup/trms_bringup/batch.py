"""The batch engine: N in-process runs of one scenario advanced together, no ROS.

The runs may differ in what a Monte Carlo draw changes: the plant's parameters, the random
seed (encoder noise), the encoder noise level, the disturbances' amplitudes and instants, and
the gains (``controller.gains``: a tuner's candidates). They share the rest: law, state source,
the controller's and the estimator's model, reference, safety limits, duration and rate.

There is no second copy of the physics, of a law or of an estimator here. The batch builds the
single engine's own objects (:class:`~trms_plant.model.TrmsPlant`,
:class:`~trms_control.laws.Controller`, :class:`~trms_estimation.estimator.Estimator`) with
numpy arrays of shape (N,) where one run has floats: the plant's parameters (one element per
run) and the models' parameters (the nominal model, repeated), so the state becomes arrays too.
Their code is written over floats; the few decisions it takes on a value go through
:mod:`trms_common.arith`, which does them per element. Per period both engines run
:func:`trms_bringup.engine.period`. So run k of a batch is the single
engine's run of the same scenario, to rounding: the tests hold them to 1e-9 for every law and
state source (numpy's tanh and exp may differ from math's in the last bit).

Why numpy and not a compiled kernel (numba): the single engine, the nodes and the batch then
run one source, with nothing to compile and no new dependency; a numpy operation on 500
elements costs about what it costs on one, so the batch's cost per run falls as 1/N until the
arithmetic itself dominates (docs/robustness.md has the figures).
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from trms_common.config import ConfigError
from trms_common.sources import is_estimated
from trms_control.laws import AXES, Controller, build_axis, validate_gains
from trms_estimation.estimator import Estimator
from trms_plant.disturbances import Disturbance
from trms_plant.model import TrmsPlant, quantized
from trms_plant.params import PARAMETER_NAMES, PlantParams, SensorConfig
from trms_interface.safety import BatchSafety

from .engine import Engine, period
from .scenario import Scenario

NOISE_BLOCK = 1024      # the plant core draws its encoder noise in blocks of this many


def batch_params(params: list, name: str = 'batch') -> PlantParams:
    """One :class:`PlantParams` whose fields are arrays: element k is ``params[k]``'s."""
    return PlantParams(name=name, **{n: np.array([getattr(p, n) for p in params], dtype=float)
                                     for n in PARAMETER_NAMES})


def repeated(params: PlantParams, runs: int) -> PlantParams:
    """``params`` for each of ``runs`` runs (a model every run shares)."""
    return batch_params([params] * runs, params.name)


class BatchPlant(TrmsPlant):
    """:class:`TrmsPlant` over a batch. Its parameters and disturbance schedules are arrays
    (one element per run); its encoder noise comes from one generator per run, drawn in the
    blocks and the order the plant core draws them for one run, so that run k sees the noise
    its own scenario's seed gives."""

    def __init__(self, config, seeds, noise_std):
        self.seeds = [int(s) for s in seeds]
        self.noise_std = np.asarray(noise_std, dtype=float)
        super().__init__(config)

    def reset(self, x0=None, rng=None) -> tuple:
        """Every run's state to ``x0`` (or the configuration's), one generator per run's seed;
        the state as arrays."""
        x = super().reset(x0, rng)
        runs = len(self.seeds)
        self.x = tuple(v + np.zeros(runs) for v in x)
        self.stop_hits = np.zeros(runs, dtype=int)
        self._rngs = [np.random.default_rng(s) for s in self.seeds]
        self._block, self._used = None, NOISE_BLOCK
        return self.x

    def measure(self) -> tuple:
        """Every run's encoder angles (rad): the zero offsets, the noise of its own generator,
        the quantization."""
        psi, phi = self.x[0], self.x[2]
        if self._zero is not None:
            psi, phi = psi + self._zero[0], phi + self._zero[1]
        if self.noise_std.any():
            if self._used == NOISE_BLOCK:
                # as TrmsPlant.measure: noise_std times a block of standard normals, per run
                self._block = np.stack([s * g.standard_normal(NOISE_BLOCK)
                                        for s, g in zip(self.noise_std, self._rngs)], axis=1)
                self._used = 0
            psi = psi + self._block[self._used]
            phi = phi + self._block[self._used + 1]
            self._used += 2
        return quantized(psi, phi, self.config.sensor.quantum)


@dataclass
class BatchResult:
    """Arrays of a batch, one row per period, the run last: t (n,), the true angles and rates,
    the commands and the applied voltages; :meth:`run` gives run k's as views."""

    t: np.ndarray
    truth: np.ndarray           # (n, 4, N): psi, psi', phi, phi'
    reference: np.ndarray       # (n, 2, 4), shared
    command: np.ndarray         # (n, 2, N)
    applied: np.ndarray         # (n, 2, N)
    stop_hits: np.ndarray       # (N,)

    def __len__(self) -> int:
        return self.truth.shape[2]

    def run(self, k: int) -> 'RunView':
        """Run ``k``'s series, as a single engine's result holds them."""
        return RunView(self.t, self.truth[:, :, k], self.reference, self.command[:, :, k],
                       self.applied[:, :, k])


@dataclass
class RunView:
    """One run of a batch with the fields of :class:`~trms_bringup.engine.RunResult` that the
    metrics read (``truth`` has the angles and rates only)."""

    t: np.ndarray
    truth: np.ndarray
    reference: np.ndarray
    command: np.ndarray
    applied: np.ndarray


def _alike(scenarios: list) -> None:
    """What a batch shares must be equal across its scenarios; ConfigError naming the first
    difference."""
    base = scenarios[0]
    shared = ('duration', 'rate_hz', 'reference', 'controller', 'estimator', 'safety',
              'open_loop', 'bridge')
    per_run = ('perturbation', 'noise_std', 'disturbances')

    def without_gains(s):
        return {k: v for k, v in s.controller.items() if k != 'gains'}

    for s in scenarios[1:]:
        for f in shared:
            if f == 'controller':
                differ = without_gains(s) != without_gains(base)
            else:
                differ = getattr(s, f) != getattr(base, f)
            if differ:
                raise ConfigError(f'batch: {s.name}: {f} differs from {base.name}\'s')
        a = {k: v for k, v in s.plant.items() if k not in per_run}
        b = {k: v for k, v in base.plant.items() if k not in per_run}
        if a != b:
            raise ConfigError(f'batch: {s.name}: the plant block differs from {base.name}\'s '
                              f'beyond {", ".join(per_run)}')
    if not base.closed_loop:
        raise ConfigError('batch: closed-loop scenarios only')
    if base.on_rig:
        raise ConfigError('batch: a rig scenario runs on the rig, not in a batch')
    if any(s.faults for s in scenarios):
        raise ConfigError('batch: a scenario with faults runs alone (trms run), not in a batch')


def _batch_disturbances(configs: list) -> tuple:
    """The runs' disturbance schedules as one, amplitudes and instants as arrays."""
    first = configs[0].disturbances
    for c in configs[1:]:
        if [(d.channel, d.kind) for d in c.disturbances] != [(d.channel, d.kind) for d in first]:
            raise ConfigError('batch: the runs\' disturbances differ in channel or kind')
    out = []
    for i, d in enumerate(first):
        if d.kind == 'gust':
            raise ConfigError('batch: a gust draws from the plant\'s generator between its '
                              'noise blocks; the batch engine does not offer gusts yet')
        values = {f.name: np.array([getattr(c.disturbances[i], f.name) for c in configs])
                  for f in fields(Disturbance) if f.name in ('amplitude', 't0', 't1', 'width',
                                                             'frequency', 'phase')}
        out.append(replace(d, **values))
    return tuple(out)


def _batch_axes(configs: list) -> list:
    """The law's axes with each gain an array over the runs (each run's gains checked)."""
    law = configs[0].law
    axes = []
    for a in AXES:
        per_run = [validate_gains(law, c.gains[law][a], f'{law}.{a}') for c in configs]
        axes.append(build_axis(law, {g: np.array([r[g] for r in per_run]) for g in per_run[0]}))
    return axes


class BatchEngine:
    """Runs ``scenarios`` (alike but for their draws) together; :meth:`run` returns a
    :class:`BatchResult` whose run k equals ``Engine(scenarios[k]).run()``."""

    def __init__(self, scenarios: list):
        if not scenarios:
            raise ConfigError('batch: no scenario to run')
        _alike(scenarios)
        self.scenarios = list(scenarios)
        base: Scenario = scenarios[0]
        self.base = base
        runs = len(scenarios)
        configs = [s.plant_config() for s in scenarios]
        if any(c.perturbation_random > 0.0 for c in configs):
            raise ConfigError('batch: perturbation_random draws inside the plant; give each run '
                              'its perturbation (trms montecarlo --perturb does)')
        plant_cfg = replace(configs[0], params=batch_params([c.params for c in configs]),
                            disturbances=_batch_disturbances(configs),
                            sensor=SensorConfig(configs[0].sensor.counts_per_turn, 0.0))
        self.plant = BatchPlant(plant_cfg, [s.seed for s in scenarios],
                                [c.sensor.noise_std for c in configs])
        ctrl = base.controller_config()
        self.controller = Controller(replace(ctrl, params=repeated(ctrl.params, runs)),
                                     _batch_axes([s.controller_config() for s in scenarios]))
        self.safety = BatchSafety(base.safety_config(), runs)
        if is_estimated(base.source):
            est = base.estimator_config()
            self.estimator = Estimator(replace(est, params=repeated(est.params, runs)))
        else:
            self.estimator = None
        self.single = Engine(base)          # its reference, period and step count
        self.period_ns, self.dt = self.single.period_ns, self.single.dt

    def run(self, steps: int | None = None) -> BatchResult:
        """Run ``steps`` periods (default: the scenario's) of every run together; the
        :class:`BatchResult`."""
        n = self.base.steps if steps is None else steps
        runs = len(self.scenarios)
        single = self.single
        single.reset()
        plant, ctrl, safety, est = self.plant, self.controller, self.safety, self.estimator
        plant.reset()
        ctrl.reset()
        safety.reset()
        if est is not None:
            est.reset()
        dt = self.dt
        T = np.arange(n, dtype=np.int64) * self.period_ns * 1e-9
        refs = [single.reference_at(k) for k in range(n)]      # shared by the runs
        X = np.empty((n, 4, runs))
        U = np.empty((n, 2, runs))
        A = np.empty((n, 2, runs))
        y = plant.measure()
        a = (0.0, 0.0)
        for k in range(n):
            t = k * self.period_ns * 1e-9
            x, _, u, a, y = period(plant, est, ctrl, safety, t, dt, y, a, refs[k])
            # row by row: numpy converts a tuple of arrays element by element
            Xk, Uk, Ak = X[k], U[k], A[k]
            Xk[0], Xk[1], Xk[2], Xk[3] = x[0], x[1], x[2], x[3]
            Uk[0], Uk[1] = u
            Ak[0], Ak[1] = a
        R = np.array(refs, dtype=float).reshape(n, 2, 4)
        return BatchResult(T, X, R, U, A, plant.stop_hits)


def run_batch(scenarios: list, steps: int | None = None) -> BatchResult:
    """The scenarios (alike but for the plant's draws) run together on the batch engine."""
    return BatchEngine(scenarios).run(steps)
