"""Real-time factor of a lockstep graph run (trms run) and of the in-process engine (trms sim).

Usage: .venv/bin/python bench/lockstep_rtf.py [--scenario NAME] [--duration S] [--source SRC]
       [--sim-runs N] [--layouts container,container+recorder-apart,isolated]
Prints JSON. The graph figures include the recorder (inside the container, or its own
process for ``container+recorder-apart``), one run per layout, back to back. ``wall_s`` counts
from the launcher's first spin to the end of the run, so it includes the start gate's 2 s
delay; ``stepping_real_time_factor`` leaves that out (sample 0 to the last sample, from the
bag's reception times). ``TRMS_PURE_PYTHON=1``: the model's kernels (the RK4 step, the output
derivatives) in Python instead of their compiled twins (``compiled_kernels`` in the output says
which ran).
"""
import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from trms_analysis.bag import read_bag
from trms_engines.engine import Engine
from trms_bringup.graph_launch import run_scenario_graph
from trms_bringup.scenario import load_scenario, scenario_from_mapping
from trms_common.config import load_yaml
from trms_plant.model import compiled_kernels_available

from cpu import NodeCpu


def stepping_rtf(bag_dir: Path, rate_hz: float) -> float | None:
    """Plant time over the wall time from sample 0 to the last one (as the plant sent them:
    a lockstep bag's log times are simulated time)."""
    log = read_bag(bag_dir).publish_ns('/trms/measurement')
    span = (log[-1] - log[0]) * 1e-9 if log.size > 1 else 0.0
    return round((log.size - 1) / rate_hz / span, 2) if span > 0 else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--scenario', default='case41_step_disturbance')
    ap.add_argument('--duration', type=float, default=10.0)
    ap.add_argument('--source', default=None, help='controller state source override')
    ap.add_argument('--sim-runs', type=int, default=5, help='engine runs (median reported)')
    ap.add_argument('--layouts', default='container,isolated',
                    help='comma-separated: container, container+recorder-apart, isolated')
    args = ap.parse_args()
    d = load_yaml(load_scenario(args.scenario).path)
    d['duration'] = args.duration
    if args.source:
        d['controller']['source'] = args.source
    scn = scenario_from_mapping(d)
    out = {'bench': 'lockstep_rtf', 'scenario': scn.name, 'source': scn.source,
           'plant_time_s': scn.duration, 'compiled_kernels': compiled_kernels_available()}
    # The engine runs several times (this machine's speed drifts by 20 % over seconds): the
    # median is the figure, the first run (cold caches, interpreter specialisation) is shown.
    eng = Engine(scn.config)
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
    out['graph'] = {}
    for layout in args.layouts.split(','):
        # A container's lockstep run lasts 2-4 s: sample from half a second in (start-up
        # done), often enough that the last sample falls within 0.1 s of its end.
        cpu_meter = NodeCpu(settle_s=0.5, every_s=0.1)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            data, codes, wall = run_scenario_graph(
                scn, Path(tmp), domain_id=None, layout=layout.split('+')[0],
                recorder_in_container=not layout.endswith('+recorder-apart'))
            total = time.perf_counter() - t0
            stepping = stepping_rtf(Path(tmp) / 'bag', scn.rate_hz)
        cpu = cpu_meter.stop()
        out['graph'][layout] = {
            'wall_s': round(wall, 3), 'total_with_startup_s': round(total, 3),
            'real_time_factor': round(scn.duration / wall, 2), 'samples': len(data),
            'stepping_real_time_factor': stepping,
            'cpu_cores_total': cpu.pop('total'), 'cpu_cores_per_process': cpu,
            'exit_codes': codes}
    print(json.dumps(out, indent=2))


if __name__ == '__main__':
    main()
