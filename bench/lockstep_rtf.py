"""Real-time factor of a lockstep graph run (trms run) and of the in-process engine (trms sim).

Usage: .venv/bin/python bench/lockstep_rtf.py [--scenario NAME] [--duration S] [--source SRC]
       [--sim-runs N]
Prints JSON. The graph figure includes the recorder; wall time counts from sample 0 to the
observer seeing the last sample (process start-up excluded, reported separately).
"""
import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from trms_bringup.engine import Engine
from trms_bringup.graph_launch import run_scenario_graph
from trms_bringup.scenario import load_scenario, scenario_from_mapping
from trms_plant.params import load_yaml

from cpu import NodeCpu


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--scenario', default='case41_step_disturbance')
    ap.add_argument('--duration', type=float, default=10.0)
    ap.add_argument('--source', default=None, help='controller state source override')
    ap.add_argument('--sim-runs', type=int, default=5, help='engine runs (median reported)')
    args = ap.parse_args()
    d = load_yaml(load_scenario(args.scenario).path)
    d['duration'] = args.duration
    if args.source:
        d['controller']['source'] = args.source
    scn = scenario_from_mapping(d)
    out = {'bench': 'lockstep_rtf', 'scenario': scn.name, 'source': scn.source,
           'plant_time_s': scn.duration}
    # The engine runs several times (this machine's speed drifts by 20 % over seconds): the
    # median is the figure, the first run (cold caches, interpreter specialisation) is shown.
    eng = Engine(scn)
    walls = []
    for _ in range(args.sim_runs):
        t0 = time.perf_counter()
        eng.run()
        walls.append(time.perf_counter() - t0)
    med = statistics.median(walls)
    out['sim'] = {'runs': len(walls), 'wall_s_median': round(med, 3),
                  'real_time_factor': round(scn.duration / med, 1),
                  'real_time_factor_first': round(scn.duration / walls[0], 1),
                  'real_time_factor_best': round(scn.duration / min(walls), 1),
                  'us_per_step': round(med / scn.steps * 1e6, 2)}
    cpu_meter = NodeCpu()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        data, codes, wall = run_scenario_graph(scn, Path(tmp), domain_id=None)
        total = time.perf_counter() - t0
    cpu = cpu_meter.stop()
    out['graph'] = {'wall_s': round(wall, 3), 'total_with_startup_s': round(total, 3),
                    'real_time_factor': round(scn.duration / wall, 2), 'samples': len(data),
                    'cpu_cores_total': cpu.pop('total'), 'cpu_cores_per_node': cpu,
                    'exit_codes': codes}
    print(json.dumps(out, indent=2))


if __name__ == '__main__':
    main()
