"""Realtime graph at 1 kHz with the recorder on: loop latency, on-time share, CPU per node.

Usage: .venv/bin/python bench/loop_latency.py [--duration 30] [--scenario NAME]
                                              [--executor events|single]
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
import threading
import time
from pathlib import Path

from trms_analysis.bag import read_bag, timing
from trms_bringup import graph_launch
from trms_bringup.scenario import load_scenario


def num(value, digits=1):
    return round(float(value), digits) if value is not None else None


def cpu_seconds(pid: int) -> float:
    try:
        fields = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def rate(bag) -> float | None:
    """Samples per second of wall time, from the recorder's reception times."""
    log = bag.log_ns('/trms/measurement')
    return round((log.size - 1) / ((log[-1] - log[0]) * 1e-9), 1) if log.size > 1 else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=30.0)
    ap.add_argument('--scenario', default='case42_sine')
    ap.add_argument('--executor', choices=['events', 'single'], default='events')
    args = ap.parse_args()
    os.environ['TRMS_EXECUTOR'] = args.executor
    scn = load_scenario(args.scenario, duration=args.duration)
    samples = {'launcher': [os.getpid(), None, None]}

    def remember(orig):                     # each process's pid, for the CPU figures
        def add(self, name, *a, **kw):
            proc = orig(self, name, *a, **kw)
            samples[name] = [proc.pid, None, None]
            return proc
        return add

    graph_launch.Graph.add = remember(graph_launch.Graph.add)
    graph_launch.Graph.add_process = remember(graph_launch.Graph.add_process)
    stop = threading.Event()

    def sampler():                          # CPU at the start and the end of stepping
        time.sleep(3.0)
        for v in samples.values():
            v[1] = (time.monotonic(), cpu_seconds(v[0]))
        while not stop.wait(0.5):
            for v in samples.values():
                c = cpu_seconds(v[0])
                if c:
                    v[2] = (time.monotonic(), c)

    th = threading.Thread(target=sampler, daemon=True)
    th.start()
    with tempfile.TemporaryDirectory() as tmp:
        data, codes, wall = graph_launch.run_scenario_graph(
            scn, Path(tmp), mode='realtime', domain_id=None)
        stop.set()
        bag = read_bag(Path(tmp) / 'bag')
        t = timing(bag)
    diag = data.info.get('plant_diagnostics', {})
    cpu = {name: round((v[2][1] - v[1][1]) / (v[2][0] - v[1][0]), 3)
           for name, v in samples.items() if v[1] and v[2] and v[2][0] > v[1][0]}
    out = {'bench': 'loop_latency', 'executor': args.executor, 'scenario': scn.name,
           'duration_s': args.duration, 'samples': len(data),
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
           'gaps': t['gaps'], 'cpu_cores_per_node': cpu,
           'cpu_cores_total': round(sum(cpu.values()), 3), 'exit_codes': codes}
    print(json.dumps(out, indent=2))


if __name__ == '__main__':
    main()
