"""The machine's floor for a 1 kHz loop: how late a bare Python loop wakes at absolute deadlines.

No ROS and no work in the loop: it sleeps to ``start + k periods``, notes how late it woke,
and goes on. Whatever share of periods this loop wakes more than ``--late-us`` late, no node
of the graph can answer on time in them either (a command must arrive before the next sample),
so run it beside the realtime benches to tell the graph's misses from the machine's. The
thread runs at SCHED_FIFO (``--priority``, 0 for normal scheduling) where permitted, as the
plant's sampling does; the CPU time the hypervisor took over the run (``steal``) is reported.
Percentiles are the plant's own (``trms_common.timing.LatencyStats``: to the 10 us bin).
``--wait executor`` waits as the container's spinner does, in an EventsExecutor's
``spin_once(timeout)`` (a node with nothing to do on it), instead of ``time.sleep``.

    .venv/bin/python bench/timer_floor.py --duration 30 [--wait executor]
"""
import argparse
import json
import time

from cpu import stolen_seconds
from trms_common.timing import LatencyStats, raise_priority


def sleeper(wait: str):
    """``sleep(seconds)`` by ``time.sleep`` or in an EventsExecutor, and its teardown."""
    if wait == 'sleep':
        return time.sleep, lambda: None
    import rclpy
    from trms_common.ros_executor import make_executor, teardown_nodes
    rclpy.init()
    node = rclpy.create_node('timer_floor')
    executor = make_executor()
    executor.add_node(node)
    return ((lambda s: executor.spin_once(timeout_sec=s)),
            (lambda: teardown_nodes(executor, [node])))


def measure(duration_s: float, period_s: float, priority: int, late_us: float,
            wait: str = 'sleep', bin_s: float = 0.0) -> dict:
    """The floor over ``duration_s``; with ``bin_s``, also the share of periods on time (woken
    within a period) in each ``bin_s`` of it, as ``on_time_per_bin``, and the share woken
    within ``late_us``, as ``within_late_per_bin`` (a loop whose work takes the rest of the
    period is on time only then)."""
    sleep, close = sleeper(wait)
    scheduling = raise_priority(priority)
    period_ns = round(period_s * 1e9)
    late_ns = round(late_us * 1e3)
    n = round(duration_s / period_s)
    stats = LatencyStats(period_ns)     # the plant's own statistics: "on time" = within a period
    later = 0
    per_bin = round(bin_s / period_s) if bin_s > 0 else 0
    bins, late_in_bin, within, later_in_bin = [], 0, [], 0
    steal0, wall0 = stolen_seconds(), time.monotonic()
    start_unix = time.time() + period_s
    start = time.monotonic_ns() + period_ns
    for k in range(n):
        deadline = start + k * period_ns
        left = deadline - time.monotonic_ns()
        while left > 0:             # an executor may return early (an event)
            sleep(left * 1e-9)
            left = deadline - time.monotonic_ns()
        late = time.monotonic_ns() - deadline
        stats.add(late)
        later += late > late_ns
        if per_bin:
            late_in_bin += late >= period_ns
            later_in_bin += late > late_ns
            if (k + 1) % per_bin == 0:
                bins.append(round(1 - late_in_bin / per_bin, 5))
                within.append(round(1 - later_in_bin / per_bin, 5))
                late_in_bin = later_in_bin = 0
    wall = time.monotonic() - wall0
    close()
    stolen = (stolen_seconds() - steal0) / wall
    return {'bench': 'timer_floor', 'duration_s': duration_s, 'period_us': period_s * 1e6,
            'wait': wait, 'scheduling': scheduling, 'periods': n,
            'late_p50_us': stats.percentile_us(50), 'late_p99_us': stats.percentile_us(99),
            'late_p99_5_us': stats.percentile_us(99.5),
            'late_max_us': round(stats.max_ns * 1e-3, 1),
            f'fraction_later_than_{late_us:g}_us': round(later / n, 5),
            'fraction_later_than_a_period': round(1 - stats.on_time / n, 5),
            'cpu_stolen_cores': round(stolen, 3),
            **({'bin_s': bin_s, 'start_unix_s': round(start_unix, 3), 'on_time_per_bin': bins,
                'within_late_per_bin': within} if per_bin else {})}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=30.0)
    ap.add_argument('--period', type=float, default=0.001, help='s')
    ap.add_argument('--priority', type=int, default=10, help='SCHED_FIFO priority; 0: normal')
    ap.add_argument('--late-us', type=float, default=800.0,
                    help='a wake-up this late leaves a loop less than the rest of the period')
    ap.add_argument('--wait', choices=['sleep', 'executor'], default='sleep')
    ap.add_argument('--bin', type=float, default=0.0,
                    help='s: also the on-time share in each bin of this length (0: none)')
    a = ap.parse_args()
    print(json.dumps(measure(a.duration, a.period, a.priority, a.late_us, a.wait, a.bin),
                     indent=1))


if __name__ == '__main__':
    main()
