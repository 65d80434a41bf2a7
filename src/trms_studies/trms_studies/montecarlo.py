"""``trms montecarlo``: how often each law meets the control bounds on a plant that is not the
controller's model, on the batch engine (:mod:`trms_engines.batch`).

A *draw* is one run's scenario: the base scenario with every non-zero plant parameter scaled
by ``1 + r``, ``r`` uniform in [-perturb, perturb] (the controller and the estimator keep the
nominal model), its own seed (encoder noise), an encoder noise level, and each disturbance's
amplitude scaled within ``disturbance`` and its instant moved within ``shift`` seconds. The
draws come from one generator seeded with ``--seed``, independently of the law, so each law
meets the same plants. A draw is a plain scenario mapping: the worst run's is written as a
YAML that ``trms sim`` and ``trms run`` reproduce.

Work goes out in batches (the unit of work: a list of draws -> their metrics), run here or in
worker processes; the numbers do not depend on how the runs were split.
"""
from __future__ import annotations

import copy
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from trms_analysis.report import AXES, KEYS, run_metrics
from trms_common.config import ConfigError
from trms_common.lifetime import die_with_parent
from trms_control.laws import check_law
from trms_plant.params import load_parameter_set

from trms_engines.batch import BatchEngine
from trms_engines.engine import Engine
from trms_engines.run_config import RunConfig
from .reproduce import BOUNDS, bound_checks, describe, step_of, violations

ENVELOPE_DECIMATION = 10        # the p5-p95 envelope of the angles at a tenth of the rate
STATS = ('mean', 'p5', 'p50', 'p95', 'worst')


@dataclass(frozen=True)
class Spread:
    """What a draw varies, and by how much."""

    perturb: float = 0.2            # relative bound per plant parameter (uniform)
    noise_std: float = 5e-4         # encoder noise standard deviation (rad)
    disturbance: float = 0.0        # relative bound on each disturbance amplitude
    shift: float = 0.0              # bound on each disturbance instant's shift (s)
    # per parameter, its own relative bound instead of ``perturb`` (an identification's
    # intervals: :func:`bounds_around`), as (name, bound) pairs
    around: tuple = ()

    def __post_init__(self):
        for name in ('perturb', 'noise_std', 'disturbance', 'shift'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(f'{name}: expected a number >= 0, got {v!r}')
        if self.perturb > 0.9 or self.disturbance > 0.9:
            raise ConfigError('perturb and disturbance: at most 0.9 (a parameter keeps its sign)')


def bounds_around(report_path) -> tuple:
    """Per parameter, the relative bound of a Monte Carlo around an identified set: an
    identified one within its 95 % interval (its half-width over its estimate), one held for
    a scaling of the model the angles cannot see not at all (the identified combinations
    carry the rig), the others (held as poorly determined, or fixed) within ``perturb``."""
    try:
        rep = json.loads(Path(report_path).read_text())
        params = rep['parameters']
    except (OSError, ValueError, KeyError) as exc:
        raise ConfigError(f'--around {report_path}: not an identification report ({exc})') \
            from None
    out = []
    for name, p in params.items():
        if p.get('ci95') and p['estimate']:           # identified, or loosely
            lo, hi = p['ci95']
            out.append((name, min(0.9, abs(hi - lo) / 2.0 / abs(p['estimate']))))
        elif 'not separable from the angles' in (p.get('held_because') or ''):
            out.append((name, 0.0))
    return tuple(out)


def draws(base: dict, runs: int, spread: Spread, seed: int = 0) -> list:
    """``runs`` scenario mappings drawn from ``base`` (see the module docstring)."""
    if runs < 1:
        raise ConfigError(f'runs: expected at least 1, got {runs}')
    rng = np.random.default_rng(seed)
    plant = base.get('plant') or {}
    varied = load_parameter_set(plant.get('parameter_set', 'seed')).varied()
    name = base.get('name', 'scenario')
    out = []
    for k in range(runs):
        d = copy.deepcopy(base)
        d['name'] = f'{name}-mc{k}'
        d['seed'] = int(rng.integers(2 ** 31))
        p = d.setdefault('plant', {})
        own = dict(spread.around)
        w = np.array([own.get(n, spread.perturb) for n in varied])
        r = rng.uniform(-w, w)
        p['perturbation'] = {n: float(v) for n, v in zip(varied, r)}
        p['noise_std'] = float(spread.noise_std)
        for dist in p.get('disturbances') or []:
            scale = 1.0 + rng.uniform(-spread.disturbance, spread.disturbance)
            dist['amplitude'] = float(dist['amplitude'] * scale)
            dist['t0'] = float(max(0.0, dist.get('t0', 0.0)
                                   + rng.uniform(-spread.shift, spread.shift)))
        out.append(d)
    return out


def with_law(mapping: dict, law: str) -> dict:
    """A copy of the scenario mapping with the controller's ``law``."""
    d = copy.deepcopy(mapping)
    d['controller'] = dict(d['controller'], law=law)
    return d


def _first_disturbance(config: RunConfig) -> float | None:
    t0 = [float(np.min(d.t0)) for d in config.plant.disturbances]
    return min(t0) if t0 else None


def run_metrics_of(config: RunConfig, run) -> dict:
    """Per-axis metrics (report.KEYS), the bounded figures (reproduce.bound_checks) and the
    bound failures of one run of ``config`` (None for the last two unless both references
    are steps)."""
    u_max = config.safety.u_max
    angles = run.truth[:, [0, 2]]
    m = run_metrics(run.t, angles, run.reference[:, :, 0], run.applied, u_max)
    step = step_of(config)
    if step is None:
        return {'metrics': m, 'bounds': None, 'failures': None}
    checks = bound_checks(run, step[0], step[1], _first_disturbance(config))
    return {'metrics': m, 'bounds': checks, 'failures': describe(violations(checks))}


def evaluate_batch(mappings: list, envelope: bool = True) -> list:
    """The unit of work: run ``mappings`` (alike but for their draws) as one batch; per run,
    its metrics, bound failures and (``envelope``) its decimated angles. Plain data only, so
    that it crosses to a worker process and back."""
    configs = [RunConfig.from_mapping(m) for m in mappings]
    res = BatchEngine(configs).run()
    out = []
    for k, config in enumerate(configs):
        run = res.run(k)
        item = run_metrics_of(config, run)
        if envelope:
            item['angles'] = run.truth[::ENVELOPE_DECIMATION][:, [0, 2]].copy()
        out.append(item)
    return out


def evaluate(mappings: list, batch: int = 250, workers: int = 1,
             progress: Callable | None = None, envelope: bool = True,
             scheduler: str | None = None) -> list:
    """Run every mapping in batches of ``batch``: here (``workers`` 1), in ``workers`` local
    processes, or on the Dask cluster whose scheduler listens at ``scheduler`` (an address
    such as ``tcp://10.0.0.5:8786``, or a ``distributed.Client``); per run what
    :func:`evaluate_batch` returns, in the order of ``mappings``."""
    if scheduler is None and workers > 1:     # every worker gets a share
        batch = min(batch, -(-len(mappings) // workers))
    batch = max(1, batch)
    chunks = [mappings[i:i + batch] for i in range(0, len(mappings), batch)]
    results = [None] * len(chunks)
    done = 0

    def finished(i, value):
        nonlocal done
        results[i] = value
        done += len(chunks[i])
        if progress:
            progress(done, len(mappings))

    if progress:
        progress(0, len(mappings))
    if scheduler is not None:
        _on_dask(scheduler, chunks, envelope, finished)
    elif workers <= 1:
        for i, c in enumerate(chunks):
            finished(i, evaluate_batch(c, envelope))
    else:
        with ProcessPoolExecutor(max_workers=workers, initializer=_worker_start,
                                 initargs=(os.getpid(),)) as pool:
            futures = {pool.submit(evaluate_batch, c, envelope): i for i, c in enumerate(chunks)}
            for f in as_completed(futures):
                finished(futures[f], f.result())
    return [item for r in results for item in r]


def _worker_start(parent: int) -> None:
    """A worker process ends with the process that started it, however that one ends: the
    kernel's parent-death signal, or at once if the parent is already gone."""
    if not die_with_parent(parent):
        os._exit(0)


def _on_dask(scheduler, chunks: list, envelope: bool, finished: Callable) -> None:
    """The batches as tasks of a Dask cluster. Its workers need this project installed (the
    same version: they run its batch engine)."""
    try:
        import distributed
    except ImportError:
        raise ConfigError('--scheduler needs the distributed package (pip install '
                          'distributed)') from None
    own = not isinstance(scheduler, distributed.Client)
    try:
        client = distributed.Client(scheduler, timeout=30) if own else scheduler
    except OSError as exc:
        raise ConfigError(f'--scheduler {scheduler}: cannot reach it ({exc})') from None
    try:
        futures = client.map(evaluate_batch, chunks, envelope=envelope, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for f in distributed.as_completed(futures):
            finished(index[f.key], f.result())
    finally:
        if own:
            client.close()


def statistics(values) -> dict:
    """mean, p5, p50, p95 and worst (the largest) of the finite values; ``nan`` counts the
    runs where the metric is undefined (a step that never settled)."""
    v = np.asarray(values, dtype=float)
    ok = v[np.isfinite(v)]
    out = {'nan': int(v.size - ok.size)}
    if ok.size == 0:
        return dict(out, **{s: math.nan for s in STATS})
    p5, p50, p95 = np.percentile(ok, [5, 50, 95])
    return dict(out, mean=float(ok.mean()), p5=float(p5), p50=float(p50), p95=float(p95),
                worst=float(ok.max()))


def severity(item, bounds=tuple(BOUNDS)) -> tuple:
    """Sort key of a run's badness: the figures out of ``bounds`` first, then the summed ITAE."""
    bad = violations(item['bounds'], bounds) if item['bounds'] is not None else []
    itae = sum(item['metrics'][a]['ITAE'] for a in AXES)
    return (len(bad), itae if math.isfinite(itae) else math.inf)


def summarize(items: list, bounds=tuple(BOUNDS)) -> dict:
    """Per axis and metric, the statistics; the share of runs within ``bounds`` (keys of
    reproduce.BOUNDS; default all), the count of each failure, and the worst run."""
    stats = {a: {k: statistics([it['metrics'][a][k] for it in items]) for k in KEYS}
             for a in AXES}
    judged = [it for it in items if it['bounds'] is not None]
    reasons, ok = {}, 0
    for it in judged:
        bad = violations(it['bounds'], bounds)
        ok += not bad
        for axis, key, _ in bad:
            reasons[f'{axis} {key}'] = reasons.get(f'{axis} {key}', 0) + 1
    within = ok / len(judged) if judged else None
    worst = max(range(len(items)), key=lambda i: severity(items[i], bounds))
    w = items[worst]['bounds']
    return {'runs': len(items), 'bounds_judged': list(bounds), 'within_bounds': within,
            'failure_counts': reasons, 'worst_run': worst,
            'worst_failures': describe(violations(w, bounds)) if w is not None else None,
            'stats': stats}


def bound_keys(keys, option: str = '--bounds') -> tuple:
    """Keys of reproduce.BOUNDS, given comma-separated or as a sequence; ConfigError naming an
    unknown one."""
    if isinstance(keys, str):
        keys = keys.split(',')
    keys = tuple(k.strip() for k in keys if k.strip())
    unknown = [k for k in keys if k not in BOUNDS]
    if unknown or not keys:
        raise ConfigError(f'{option}: unknown or no bound(s) {", ".join(unknown)}; from '
                          f'{", ".join(BOUNDS)}')
    return keys


def closed_loop_config(base: dict) -> RunConfig:
    """The configuration of the scenario document a study starts from; a ConfigError unless a
    controller drives it."""
    config = RunConfig.from_mapping(base, str(base.get('name', 'scenario')))
    if not config.closed_loop:
        raise ConfigError(f'{config.name}: a study of perturbed plants needs a closed-loop '
                          'scenario')
    return config


def montecarlo(base: dict, laws: list | None = None, runs: int = 100,
               spread: Spread = Spread(), seed: int = 0, out: Path | None = None,
               batch: int = 250, workers: int = 1, progress: Callable | None = None,
               command: str = '', scheduler: str | None = None,
               bounds=tuple(BOUNDS)) -> dict:
    """The Monte Carlo study around the closed-loop scenario document ``base``: per law (its
    own by default), the summary (:func:`summarize`); writes ``summary.json``, ``report.md``,
    the figures and ``worst_<law>.yaml`` into ``out``."""
    config = closed_loop_config(base)
    laws = [check_law(law) for law in (laws or [config.controller.law])]
    mappings = draws(base, runs, spread, seed)
    t0 = time.perf_counter()
    per_law, items_by_law = {}, {}
    for i, law in enumerate(laws):
        def step(done, total, i=i):
            if progress:
                progress(i * runs + done, len(laws) * runs)
        items = evaluate([with_law(m, law) for m in mappings], batch, workers, step,
                         scheduler=scheduler)
        items_by_law[law] = items
        per_law[law] = summarize(items, bounds)
    wall = time.perf_counter() - t0
    result = {'scenario': config.name, 'source': config.source, 'runs': runs, 'seed': seed,
              'spread': spread.__dict__, 'bounds_judged': list(bounds),
              'bounds': BOUNDS, 'wall_s': round(wall, 2), 'laws': per_law}
    if out is not None:
        write_report(out, config, result, items_by_law, mappings, command)
    return result


def worst_yaml(mapping: dict, law: str, command: str, k: int) -> str:
    """The YAML of run ``k`` (the worst for ``law``) as a scenario of its own, the command that
    drew it in its description."""
    d = with_law(mapping, law)
    d['name'] = f'{mapping["name"]}-{law}'
    d['description'] = (f'Monte Carlo run {k} (the worst for {law}) of `{command}`: the drawn '
                        'plant (perturbation), seed, noise and disturbances. trms sim and trms '
                        'run reproduce it.')
    return yaml.safe_dump(d, sort_keys=False)


def _fmt(v) -> str:
    if v is None:
        return 'n/a'
    if isinstance(v, float) and not math.isfinite(v):
        return '-'
    return f'{v:.3g}'


def report_table(result: dict, keys=('settling_time', 'overshoot_pct', 'steady_state_error',
                                     'ITAE', 'chattering_tv')) -> str:
    """The study's table per law and axis (mean, p5, p50, p95, worst of each metric, the share
    within the bounds), as Markdown."""
    lines = ['| law | within bounds | axis | metric | mean | p5 | p50 | p95 | worst | '
             'undefined |', '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    for law, s in result['laws'].items():
        share = s['within_bounds']
        head = [law, f'{100 * share:.0f} %' if share is not None else 'n/a']
        for a in AXES:
            for k in keys:
                st = s['stats'][a][k]
                lines.append(f'| {head[0]} | {head[1]} | {a} | {k} | '
                             + ' | '.join(_fmt(st[x]) for x in STATS) + f' | {st["nan"]} |')
                head = ['', '']
    return '\n'.join(lines)


def figures(out: Path, config: RunConfig, items_by_law: dict) -> list:
    """A box plot per metric and the p5-p95 envelope of the angles per law, into ``out``; the
    files."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    files = []
    laws = list(items_by_law)
    keys = ('settling_time', 'overshoot_pct', 'ITAE', 'chattering_tv')
    fig, axs = plt.subplots(len(AXES), len(keys), figsize=(3.2 * len(keys), 5.5))
    for i, a in enumerate(AXES):
        for j, k in enumerate(keys):
            data = [[v for v in (it['metrics'][a][k] for it in items_by_law[law])
                     if math.isfinite(v)] for law in laws]
            axs[i, j].boxplot([d if d else [math.nan] for d in data], whis=(5, 95))
            axs[i, j].set_xticks(range(1, len(laws) + 1), laws)
            axs[i, j].set_title(f'{a} {k}', fontsize=9)
    fig.tight_layout()
    path = out / 'metrics_boxplot.png'
    fig.savefig(path, dpi=72)
    plt.close(fig)
    files.append(path)
    eng = Engine(config)
    t = np.arange(0, config.steps, ENVELOPE_DECIMATION) / config.rate_hz
    yd = np.array([[eng.reference_at(int(k))[i][0] for i in range(2)]
                   for k in range(0, config.steps, ENVELOPE_DECIMATION)])
    fig, axs = plt.subplots(1, len(AXES), figsize=(11, 4))
    for i, a in enumerate(AXES):
        axs[i].plot(t, yd[:, i], 'k--', lw=1, label='y_d')
        for law in laws:
            ang = np.stack([it['angles'][:, i] for it in items_by_law[law]])
            lo, mid, hi = np.percentile(ang, [5, 50, 95], axis=0)
            line, = axs[i].plot(t[:mid.size], mid, lw=1, label=f'{law} p50')
            axs[i].fill_between(t[:mid.size], lo, hi, alpha=0.25, color=line.get_color(),
                                label=f'{law} p5-p95')
        axs[i].set_xlabel('t (s)')
        axs[i].set_ylabel(f'{a} (rad)')
    axs[0].legend(fontsize=8)
    fig.tight_layout()
    path = out / 'angles_envelope.png'
    fig.savefig(path, dpi=72)
    plt.close(fig)
    files.append(path)
    return files


def write_report(out: Path, config: RunConfig, result: dict, items_by_law: dict, mappings: list,
                 command: str) -> None:
    """``report.md``, ``summary.json``, the worst runs' YAML and the figures into ``out``."""
    import json
    out.mkdir(parents=True, exist_ok=True)
    for law, s in result['laws'].items():
        k = s['worst_run']
        (out / f'worst_{law}.yaml').write_text(worst_yaml(mappings[k], law, command, k))
        s['worst_scenario'] = f'worst_{law}.yaml'
    (out / 'summary.json').write_text(json.dumps(result, indent=1, default=float) + '\n')
    figs = figures(out, config, items_by_law)
    sp = result['spread']
    lines = [f'# Monte Carlo: {config.name}', '',
             f'`{command}`: {result["runs"]} runs per law in {result["wall_s"]:.0f} s, the '
             f'controller on the {result["source"]} state. Each run '
             f'scales every non-zero plant parameter by 1 + r, r uniform in '
             + (f'+-{sp["perturb"]:g}' if not sp.get('around') else
                'its identified 95 % interval (held parameters: not varied where the model '
                f'cannot see them, else +-{sp["perturb"]:g})')
             + ' (the controller and estimator keep the nominal model), '
             f'encoder noise {sp["noise_std"]:g} rad, disturbance amplitudes within '
             f'+-{sp["disturbance"]:g} and instants within +-{sp["shift"]:g} s.', '',
             'Within bounds, per axis (the bounds of trms reproduce): settling under 6 s, '
             'overshoot under 5 %, steady-state error under 1 % of the step, |u| <= 2.5 V, '
             'chattering under 20 V/s, judged on the step before the first disturbance, and the '
             'disturbance rejected to within 2 % of the step by the end. Judged here: '
             + ', '.join(f'`{b}`' for b in result['bounds_judged']) + '.', '',
             report_table(result), '', '## Why runs failed', '']
    for law, s in result['laws'].items():
        counts = ', '.join(f'{k}: {v}' for k, v in sorted(s['failure_counts'].items(),
                                                          key=lambda kv: -kv[1]))
        lines.append(f'- {law}: {counts or "none"}; worst run {s["worst_run"]} '
                     f'(`{s["worst_scenario"]}`): {"; ".join(s["worst_failures"] or []) or "-"}')
    lines += ['', '## Figures', ''] + [f'![{p.stem}]({p.name})' for p in figs]
    (out / 'report.md').write_text('\n'.join(lines) + '\n')
