"""The machine's floor for a 1 kHz loop: how late a bare Python loop wakes at absolute deadlines.

No ROS and no work in the loop: it sleeps to ``start + k periods``, notes how late it woke,
and goes on. Whatever share of periods this loop wakes more than ``--late-us`` late, no node
of the graph can answer on time in them either (a command must arrive before the next sample),
so run it beside the realtime benches to tell the graph's misses from the machine's. The
thread runs at SCHED_FIFO (``--priority``, 0 for normal scheduling) where permitted, as the
plant's sampling does; the CPU time the hypervisor took over the run (``steal``) is reported.

    .venv/bin/python bench/timer_floor.py --duration 30
"""
import argparse
import json
import math
import time

from cpu import stolen_seconds
from trms_common.timing import raise_priority


def percentile(sorted_us, q: float) -> float:
    return sorted_us[min(len(sorted_us) - 1, max(0, math.ceil(q / 100 * len(sorted_us)) - 1))]


def measure(duration_s: float, period_s: float, priority: int, late_us: float) -> dict:
    scheduling = raise_priority(priority)
    period_ns = round(period_s * 1e9)
    n = round(duration_s / period_s)
    late = [0.0] * n
    steal0, wall0 = stolen_seconds(), time.monotonic()
    start = time.monotonic_ns() + period_ns
    for k in range(n):
        deadline = start + k * period_ns
        wait = deadline - time.monotonic_ns()
        if wait > 0:
            time.sleep(wait * 1e-9)
        late[k] = (time.monotonic_ns() - deadline) * 1e-3
    wall = time.monotonic() - wall0
    stolen = (stolen_seconds() - steal0) / wall
    s = sorted(late)
    return {'bench': 'timer_floor', 'duration_s': duration_s, 'period_us': period_s * 1e6,
            'scheduling': scheduling, 'periods': n,
            'late_p50_us': round(percentile(s, 50), 1), 'late_p99_us': round(percentile(s, 99), 1),
            'late_p99_5_us': round(percentile(s, 99.5), 1), 'late_max_us': round(s[-1], 1),
            f'fraction_later_than_{late_us:g}_us': round(sum(v > late_us for v in late) / n, 5),
            'fraction_later_than_a_period': round(sum(v > period_s * 1e6 for v in late) / n, 5),
            'cpu_stolen_cores': round(stolen, 3)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=30.0)
    ap.add_argument('--period', type=float, default=0.001, help='s')
    ap.add_argument('--priority', type=int, default=10, help='SCHED_FIFO priority; 0: normal')
    ap.add_argument('--late-us', type=float, default=800.0,
                    help='a wake-up this late leaves a loop less than the rest of the period')
    a = ap.parse_args()
    print(json.dumps(measure(a.duration, a.period, a.priority, a.late_us), indent=1))


if __name__ == '__main__':
    main()
