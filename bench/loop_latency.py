"""Realtime graph at 1 kHz with the recorder on: loop latency, on-time share, CPU per node.

Usage: .venv/bin/python bench/loop_latency.py [--duration 30] [--scenario NAME]
                                              [--layouts container,isolated]
                                              [--executor events|single]
One run per layout, back to back (``container+recorder-apart``: the recorder in a process of
its own); ``--scenario rig_emulated_step`` measures the rig path (bridge and device emulator).
Latency = arrival of the command at the plant (or bridge) minus the stamp of the sample it
answers, measured by the plant itself (its diagnostics); on time = before the next sample.
``recorder_view`` gives the same from the recorder's reception times (what ``trms analyze``
can see in a bag; the recorder runs at normal priority, so it sees later). Deadline misses:
plant wake-ups more than a period late. CPU per node from /proc (user + system time over the
run, in cores). Prints JSON.
"""
import argparse
import json
import os
import tempfile
from pathlib import Path

from trms_analysis.bag import read_bag, timing
from trms_bringup import graph_launch
from trms_bringup.scenario import load_scenario

from cpu import NodeCpu


def num(value, digits=1):
    return round(float(value), digits) if value is not None else None


def rate(bag) -> float | None:
    """Samples per second of wall time, from the recorder's reception times."""
    log = bag.log_ns('/trms/measurement')
    return round((log.size - 1) / ((log[-1] - log[0]) * 1e-9), 1) if log.size > 1 else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=30.0)
    ap.add_argument('--scenario', default='case42_sine')
    ap.add_argument('--layouts', default='container,isolated',
                    help='comma-separated: container, container+recorder-apart, isolated')
    ap.add_argument('--executor', choices=['events', 'single'], default='events')
    args = ap.parse_args()
    os.environ['TRMS_EXECUTOR'] = args.executor
    scn = load_scenario(args.scenario, duration=args.duration)
    out = {'bench': 'loop_latency', 'executor': args.executor, 'scenario': scn.name,
           'duration_s': args.duration, 'layouts': {}}
    for layout in args.layouts.split(','):
        out['layouts'][layout] = run(scn, layout)
    print(json.dumps(out, indent=2))


def run(scn, layout: str) -> dict:
    cpu_meter = NodeCpu()
    with tempfile.TemporaryDirectory() as tmp:
        data, codes, wall = graph_launch.run_scenario_graph(
            scn, Path(tmp), mode='realtime', domain_id=None, layout=layout.split('+')[0],
            recorder_in_container=not layout.endswith('+recorder-apart'))
        cpu = cpu_meter.stop()
        bag = read_bag(Path(tmp) / 'bag')
        t = timing(bag)
    diag = data.info.get('plant_diagnostics', {})
    return {'samples': len(data),
            'achieved_rate_hz': rate(bag),
            'scheduling': diag.get('scheduling'),
            # measured where the command arrives (the plant: sample stamp -> command)
            'latency_p50_us': num(diag.get('loop_latency_p50_us')),
            'latency_p99_us': num(diag.get('loop_latency_p99_us')),
            'latency_max_us': num(diag.get('loop_latency_max_us')),
            'on_time_fraction': num(diag.get('loop_on_time_fraction'), 4),
            'commands_answered': int(float(diag.get('loop_answered', 0))),
            # the same from the recorder's reception times (what trms analyze reports)
            'recorder_view': {'latency_p50_us': round(t['latency_p50_us'], 1),
                              'latency_p99_us': round(t['latency_p99_us'], 1),
                              'latency_max_us': round(t['latency_max_us'], 1),
                              'on_time_fraction': round(t['on_time_fraction'], 4)},
            'deadline_misses': int(diag.get('deadline_misses', -1)),
            'late_commands': int(diag.get('late_commands', -1)),
            'gaps': t['gaps'], 'cpu_cores_total': cpu.pop('total'),
            'cpu_cores_per_process': cpu, 'exit_codes': codes}


if __name__ == '__main__':
    main()
