"""Runs per second of a Monte Carlo draw set: the batch engine against the single engine in a
process pool, in one run.

Usage: .venv/bin/python bench/batch.py [--scenario NAME] [--law L] [--source SRC] [--runs N]
       [--batch N] [--workers N] [--pool-runs N] [--duration S]
Prints JSON. Both sides run the same draws (+-20 % parameters, encoder noise, as
``trms montecarlo``), engine only (no metrics): ``batch`` advances ``--runs`` runs in batches
of ``--batch`` on ``--workers`` processes; ``pool`` runs the first ``--pool-runs`` of them one
by one through ``Engine`` on as many processes. ``montecarlo`` times the whole command's
work on the batch engine (metrics and bounds included, no figures).
"""
import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor

from trms_engines.batch import run_batch
from trms_engines.engine import Engine
from trms_studies.montecarlo import Spread, draws, evaluate, with_law
from trms_bringup.scenario import load_scenario, scenario_from_mapping
from trms_common.config import load_yaml


def _batch(mappings):
    t0 = time.process_time()
    run_batch([scenario_from_mapping(m).config for m in mappings])
    return time.process_time() - t0


def _single(mapping):
    Engine(scenario_from_mapping(mapping).config).run()
    return 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--scenario', default='case41_step_disturbance')
    ap.add_argument('--law', default='ismc')
    ap.add_argument('--source', default=None, help='controller state source override')
    ap.add_argument('--runs', type=int, default=1000)
    ap.add_argument('--batch', type=int, default=500)
    ap.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    ap.add_argument('--pool-runs', type=int, default=40)
    ap.add_argument('--duration', type=float, default=None)
    ap.add_argument('--skip-montecarlo', action='store_true')
    args = ap.parse_args()
    scn = load_scenario(args.scenario, duration=args.duration)
    base = dict(load_yaml(scn.path), duration=scn.duration)
    if args.source:
        base['controller'] = dict(base['controller'], source=args.source)
    ms = [with_law(m, args.law) for m in draws(base, args.runs, Spread(), seed=0)]
    chunks = [ms[i:i + args.batch] for i in range(0, len(ms), args.batch)]
    out = {'scenario': scn.name, 'law': args.law, 'source': base['controller'].get('source',
                                                                                   'truth'),
           'duration_s': scn.duration, 'rate_hz': scn.rate_hz, 'workers': args.workers}
    with ProcessPoolExecutor(args.workers) as pool:
        list(pool.map(_single, ms[:args.workers]))          # workers up, imports done
        t0 = time.perf_counter()
        cpu = sum(pool.map(_batch, chunks))
        wall = time.perf_counter() - t0
        steps = len(ms) * scn.steps
        out['batch'] = {'runs': len(ms), 'batch': args.batch, 'wall_s': round(wall, 2),
                        'runs_per_s': round(len(ms) / wall, 1),
                        'cpu_us_per_run_step': round(cpu / steps * 1e6, 3)}
        t0 = time.perf_counter()
        n = sum(pool.map(_single, ms[:args.pool_runs]))
        wall = time.perf_counter() - t0
        out['pool'] = {'runs': n, 'wall_s': round(wall, 2), 'runs_per_s': round(n / wall, 2)}
    out['speedup'] = round(out['batch']['runs_per_s'] / out['pool']['runs_per_s'], 1)
    if not args.skip_montecarlo:
        t0 = time.perf_counter()
        evaluate(ms, args.batch, args.workers, envelope=True)
        wall = time.perf_counter() - t0
        out['montecarlo'] = {'runs': len(ms), 'wall_s': round(wall, 2),
                             'runs_per_s': round(len(ms) / wall, 1)}
    print(json.dumps(out))


if __name__ == '__main__':
    main()
