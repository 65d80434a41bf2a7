"""The batch engine: N in-process runs of one configuration advanced together, no ROS.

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
:func:`trms_engines.engine.period`. So run k of a batch is the single
engine's run of the same configuration, to rounding: the tests hold them to 1e-9 for every law and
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
from .run_config import RunConfig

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
    its own run's seed gives."""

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
    """One run of a batch with the fields of :class:`~trms_engines.engine.RunResult` that the
    metrics read (``truth`` has the angles and rates only)."""

    t: np.ndarray
    truth: np.ndarray
    reference: np.ndarray
    command: np.ndarray
    applied: np.ndarray


def _alike(configs: list) -> None:
    """What a batch shares must be equal across its runs; ConfigError naming the first
    difference. The runs may differ in the plant's parameters, its encoder noise and its
    disturbances (their amplitudes and instants: :func:`_batch_disturbances`), the seed and
    the gains."""
    base = configs[0]
    shared = ('duration', 'rate_hz', 'reference', 'estimator', 'safety', 'source',
              'open_loop')

    def without_gains(c):
        ctrl = c.controller
        return None if ctrl is None else {f.name: getattr(ctrl, f.name) for f in fields(ctrl)
                                          if f.name != 'gains'}

    def shared_plant(c):
        return replace(c.plant, params=None, disturbances=(),
                       sensor=replace(c.plant.sensor, noise_std=0.0))

    for c in configs[1:]:
        for f in shared:
            if getattr(c, f) != getattr(base, f):
                raise ConfigError(f'batch: {c.name}: {f} differs from {base.name}\'s')
        if without_gains(c) != without_gains(base):
            raise ConfigError(f'batch: {c.name}: controller differs from {base.name}\'s')
        if shared_plant(c) != shared_plant(base):
            raise ConfigError(f'batch: {c.name}: the plant differs from {base.name}\'s beyond '
                              'its parameters, encoder noise and disturbances')
    if not base.closed_loop:
        raise ConfigError('batch: closed-loop runs only')
    if base.on_rig:
        raise ConfigError('batch: a rig scenario runs on the rig, not in a batch')
    if any(c.faults for c in configs):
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
    """Runs ``configs`` (:class:`~.run_config.RunConfig`, alike but for their draws)
    together; :meth:`run` returns a :class:`BatchResult` whose run k equals
    ``Engine(configs[k]).run()``."""

    def __init__(self, configs: list):
        if not configs:
            raise ConfigError('batch: no run to run')
        _alike(configs)
        self.configs = list(configs)
        base: RunConfig = configs[0]
        self.base = base
        runs = len(configs)
        plants = [c.plant for c in configs]
        if any(p.perturbation_random > 0.0 for p in plants):
            raise ConfigError('batch: perturbation_random draws inside the plant; give each run '
                              'its perturbation (trms montecarlo --perturb does)')
        plant_cfg = replace(plants[0], params=batch_params([p.params for p in plants]),
                            disturbances=_batch_disturbances(plants),
                            sensor=SensorConfig(plants[0].sensor.counts_per_turn, 0.0))
        self.plant = BatchPlant(plant_cfg, [c.seed for c in configs],
                                [p.sensor.noise_std for p in plants])
        ctrl = base.controller
        self.controller = Controller(replace(ctrl, params=repeated(ctrl.params, runs)),
                                     _batch_axes([c.controller for c in configs]))
        self.safety = BatchSafety(base.safety, runs)
        if is_estimated(base.source):
            est = base.estimator
            self.estimator = Estimator(replace(est, params=repeated(est.params, runs)))
        else:
            self.estimator = None
        self.single = Engine(base)          # its reference, period and step count
        self.period_ns, self.dt = self.single.period_ns, self.single.dt

    def run(self, steps: int | None = None) -> BatchResult:
        """Run ``steps`` periods (default: the configuration's) of every run together; the
        :class:`BatchResult`."""
        n = self.base.steps if steps is None else steps
        runs = len(self.configs)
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


def run_batch(configs: list, steps: int | None = None) -> BatchResult:
    """The runs (alike but for the plant's draws) run together on the batch engine."""
    return BatchEngine(configs).run(steps)
