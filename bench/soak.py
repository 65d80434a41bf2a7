"""A long realtime run: does it stay flat? Memory, samples, timing per minute, the bag's files.

Usage: .venv/bin/python bench/soak.py [--duration 1800] [--scenario case42_sine]
           [--layout container] [--compress zstd] [--max-bag-duration 300] [--max-bag-size 0]
           [--chain-us 130] [--bursts MS:EVERY]
One realtime graph run (``trms run``'s, recorder on) for ``--duration`` seconds, and beside it,
in a process of its own, the bare loop (``timer_floor.py``'s, the same minutes): the floor
each minute of the run is held to. While it runs, the resident memory of every process the
run started (and their helpers) every ``--every`` seconds. Prints JSON: per process its
resident memory over time and the slope after ``--warmup`` seconds (least squares, kB/s);
samples, gaps and deadline misses from the bag; the share of samples answered on time in
each minute (the plant's own count, from its diagnostics in the bag) beside the floor's share
of periods on time in the same minute, and the floor's share woken within a period less the
chain's median latency (``--chain-us``: a period the graph could have answered only then);
the bag's files and sizes. ``--bursts`` adds noise on demand: a process above the loop's
priority that takes a random core for MS ms about every EVERY s.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from trms_analysis.bag import read_bag, timing
from trms_bringup.graph_launch import run_scenario_graph
from trms_bringup.scenario import load_scenario
from trms_common.lifetime import die_with_parent

import cpu

HERE = Path(__file__).resolve().parent


def rss_kb(pid: int) -> int | None:
    try:
        with open(f'/proc/{pid}/status') as f:
            for line in f:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


class Memory(threading.Thread):
    """Every ``every`` seconds, the resident memory of each process started since (and of its
    children), as (seconds since the start, kB)."""

    def __init__(self, every: float):
        super().__init__(daemon=True)
        self.every, self.first = every, len(cpu._started)
        self.series, self.stop, self.t0 = {}, threading.Event(), time.monotonic()

    def run(self):
        while not self.stop.wait(self.every):
            t = time.monotonic() - self.t0
            for name, pid in cpu._started[self.first:]:
                for label, p in [(name, pid)] + [(f'{name}/{cpu.comm(c)}', c)
                                                 for c in cpu.children(pid)]:
                    kb = rss_kb(p)
                    if kb is not None:
                        self.series.setdefault(label, []).append((round(t, 1), kb))


def slope_kb_s(points, after_s: float) -> float | None:
    """Least-squares slope of the resident memory after ``after_s`` seconds (kB/s)."""
    pts = np.array([p for p in points if p[0] >= after_s], dtype=float)
    if len(pts) < 3:
        return None
    return round(float(np.polyfit(pts[:, 0], pts[:, 1], 1)[0]), 3)


def on_time_per_minute(bag) -> list:
    """The plant's share of samples answered on time in each minute of the run, from the
    cumulative counts its diagnostics carry (once a second): [(start, end, share)], times in
    Unix seconds (a realtime run's stamps are the wall clock's)."""
    marks = []
    for d in bag.decoded('/diagnostics'):
        for st in d.status:
            if st.name == 'trms/plant':
                v = {kv.key: kv.value for kv in st.values}
                if v.get('loop_on_time_fraction') not in (None, 'nan') and 'loop_answered' in v:
                    n = int(v['loop_answered'])
                    t = d.header.stamp.sec + d.header.stamp.nanosec * 1e-9
                    marks.append((t, n, float(v['loop_on_time_fraction']) * n))
    out = []
    if not marks:
        return out
    last = marks[0]
    for m in marks[1:]:
        if m[0] - last[0] >= 60.0:
            out.append((last[0], m[0], (m[2] - last[2]) / (m[1] - last[1])))
            last = m
    return out


def floor_share(floor: dict, start: float, end: float, key: str = 'on_time_per_bin'
                ) -> float | None:
    """The floor's share of periods on time (``key``: or woken within ``--late-us``) over its
    bins centred in [start, end)."""
    b, t0 = floor.get('bin_s'), floor.get('start_unix_s')
    shares = [s for j, s in enumerate(floor.get(key, ()))
              if start <= t0 + b * (j + 0.5) < end]
    return sum(shares) / len(shares) if shares else None


BURSTS = '''
import os, random, sys, time
burst, every, where = float(sys.argv[1]) * 1e-3, float(sys.argv[2]), sys.argv[3]
cores, start = sorted(os.sched_getaffinity(0)), time.monotonic() + 1.0
if where == 'all':          # one child per core, on one schedule: every core taken at once
    for c in cores[1:]:
        if os.fork() == 0:
            import ctypes, signal
            ctypes.CDLL(None).prctl(1, signal.SIGKILL)     # PR_SET_PDEATHSIG: with the parent
            cores = [c]
            break
    else:
        cores = cores[:1]
    os.sched_setaffinity(0, set(cores))
os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))
rng = random.Random(0)
while True:
    start += rng.uniform(0.0, 2.0 * every)
    core = rng.choice(cores)
    while time.monotonic() < start:
        time.sleep(min(0.05, max(0.0, start - time.monotonic())))
    if where != 'all':
        os.sched_setaffinity(0, {core})
    end = start + burst
    while time.monotonic() < end:
        pass
'''


def bursts(spec: str, parent: int):
    """``MS:EVERY[:all]``: a process at SCHED_FIFO 50 (above the loop's and the floor's 10)
    that takes one core, chosen at random, for MS milliseconds about every EVERY seconds: the
    noise of a shared machine, on demand, for the graph and the floor alike. With ``all``, every
    core at once (a process per core on one schedule): a stall of the whole machine, as when
    the hypervisor takes the virtual CPUs, which no thread can move away from."""
    ms, every, *where = spec.split(':')
    return subprocess.Popen([sys.executable, '-c', BURSTS, ms, every, *(where or ['one'])],
                            preexec_fn=lambda: die_with_parent(parent))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=1800.0)
    ap.add_argument('--scenario', default='case42_sine')
    ap.add_argument('--layout', default='container')
    ap.add_argument('--compress', default='zstd', choices=['none', 'zstd', 'lz4'])
    ap.add_argument('--max-bag-duration', type=float, default=300.0)
    ap.add_argument('--max-bag-size', type=int, default=0)
    ap.add_argument('--every', type=float, default=10.0, help='s between memory samples')
    ap.add_argument('--warmup', type=float, default=60.0, help='s before the slope counts')
    ap.add_argument('--chain-us', type=float, default=130.0,
                    help='us: the chain\'s median latency (sample to command); the floor is also '
                         'counted with a wake-up within a period less this (floor_less_chain)')
    ap.add_argument('--bursts', default='', metavar='MS:EVERY',
                    help='noise: a core taken for MS ms about every EVERY s, at a priority '
                         'above the loop\'s (e.g. 5:1)')
    ap.add_argument('--keep', default=None, help='keep the run folder here')
    a = ap.parse_args()
    scn = load_scenario(a.scenario, duration=a.duration)
    tmp = tempfile.TemporaryDirectory()
    run_dir = Path(a.keep) if a.keep else Path(tmp.name) / 'run'
    parent = os.getpid()
    # The floor, beside the run from before its launch to after its end; its 10 s bins are
    # matched to the run's minutes by wall time.
    floor = subprocess.Popen(
        [sys.executable, str(HERE / 'timer_floor.py'), '--duration', str(a.duration + 60),
         '--bin', '10', '--late-us', str(1e6 * scn.dt - a.chain_us)],
        stdout=subprocess.PIPE, text=True,
        env=dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE)] + sys.path)),
        preexec_fn=lambda: die_with_parent(parent))
    noise = bursts(a.bursts, parent) if a.bursts else None
    mem = Memory(a.every)
    mem.start()
    _, codes, wall = run_scenario_graph(
        scn, run_dir, mode='realtime', layout=a.layout, compression=a.compress,
        split={'max_bag_size': a.max_bag_size, 'max_bag_duration': a.max_bag_duration},
        timeout=a.duration + 300)
    mem.stop.set()
    if noise is not None:
        noise.kill()
        noise.wait()
    floor_out = json.loads(floor.communicate()[0])
    bag = read_bag(run_dir / 'bag', topics=['/trms/measurement', '/trms/command',
                                            '/diagnostics'])
    t = timing(bag)
    minutes = []
    for i, (start, end, share) in enumerate(on_time_per_minute(bag)):
        fl = floor_share(floor_out, start, end)
        fc = floor_share(floor_out, start, end, 'within_late_per_bin')
        minutes.append({'minute': i + 1, 'graph_on_time': round(share, 5),
                        'floor_on_time': round(fl, 5) if fl is not None else None,
                        'gap_pp': round(100 * (fl - share), 3) if fl is not None else None,
                        'floor_less_chain': round(fc, 5) if fc is not None else None,
                        'gap_less_chain_pp': (round(100 * (fc - share), 3) if fc is not None
                                              else None)})
    files = sorted((run_dir / 'bag').glob('*.mcap'),
                   key=lambda p: int(p.stem.rsplit('_', 1)[1]))
    print(json.dumps({
        'bench': 'soak', 'scenario': a.scenario, 'layout': a.layout, 'duration_s': a.duration,
        'compression': a.compress, 'bursts': a.bursts or None,
        'max_bag_duration_s': a.max_bag_duration,
        'max_bag_size': a.max_bag_size, 'exit_codes': codes, 'wall_s': round(wall, 1),
        'samples': bag.count('/trms/measurement'), 'samples_expected': scn.steps,
        'gaps': t['gaps'], 'deadline_misses': t.get('deadline_misses'),
        'memory_slope_kb_per_s': {k: slope_kb_s(v, a.warmup) for k, v in mem.series.items()},
        'memory_kb': {k: {'first': v[0][1], 'at_warmup': next(
            (kb for s, kb in v if s >= a.warmup), None), 'last': v[-1][1], 'max': max(
            kb for _, kb in v)} for k, v in mem.series.items() if v},
        'memory_series': mem.series,
        'on_time_per_minute': minutes,
        'worst_gap_pp': max((m['gap_pp'] for m in minutes if m['gap_pp'] is not None),
                            default=None),
        'worst_gap_less_chain_pp': max((m['gap_less_chain_pp'] for m in minutes
                                        if m['gap_less_chain_pp'] is not None), default=None),
        'floor': {k: v for k, v in floor_out.items() if not k.endswith('_per_bin')},
        'bag_files': [{'file': p.name, 'mbytes': round(p.stat().st_size / 1e6, 2)}
                      for p in files]}, indent=1))


if __name__ == '__main__':
    main()
