"""Loop timing (no ROS): latency statistics kept by a realtime loop itself, and real-time
scheduling for the processes of a realtime graph.

The latency of a sample is the time from its sampling instant (its stamp) to the arrival of
the command that answers it; on time means before the next sample. A histogram of 10 us bins
up to 50 ms keeps the cost per command constant and the memory small over any run length;
percentiles are read to the bin (10 us), the maximum exactly.
"""
from __future__ import annotations

import math
import os

import numpy as np

BIN_NS = 10_000
BINS = 5_000                   # 50 ms; later arrivals land in the last bin


class LatencyStats:
    """A loop's latency (command reception minus the sample instant) in 10-us bins: percentiles,
    maximum and the on-time share (under one period), in constant memory for any run length.
    ``bin_ns``: the bins' width (10 us; a finer one for a shorter span, such as the plant's
    answer time, its bins still ``BINS``)."""
    def __init__(self, period_ns: int, bin_ns: int = BIN_NS):
        self.period_ns = int(period_ns)
        self.bin_ns = int(bin_ns)
        self.reset()

    def reset(self) -> None:
        """No sample yet."""
        self.counts = [0] * (BINS + 1)     # a list: numpy indexing per command costs more
        self.n = 0
        self.on_time = 0
        self.max_ns = 0

    def add(self, latency_ns: int) -> None:
        """One latency (ns; a negative one counts as 0)."""
        if latency_ns < 0:
            latency_ns = 0
        self.counts[min(latency_ns // self.bin_ns, BINS)] += 1
        self.n += 1
        if latency_ns < self.period_ns:
            self.on_time += 1
        if latency_ns > self.max_ns:
            self.max_ns = latency_ns

    def percentile_us(self, q: float) -> float:
        """Upper edge of the bin holding the q-th percentile (us), the maximum if lower; NaN
        before any sample."""
        if not self.n:
            return math.nan
        rank = math.ceil(q / 100.0 * self.n)
        i = int(np.searchsorted(np.cumsum(self.counts), max(rank, 1)))   # once, when read
        return min((i + 1) * self.bin_ns, max(self.max_ns, self.bin_ns)) * 1e-3

    def summary(self) -> dict:
        """p50, p99 and max latency (us), the on-time share and the count, for diagnostics and
        reports."""
        return {'latency_p50_us': self.percentile_us(50), 'latency_p99_us': self.percentile_us(99),
                'latency_max_us': self.max_ns * 1e-3 if self.n else math.nan,
                'on_time_fraction': self.on_time / self.n if self.n else math.nan,
                'answered': self.n}


def raise_priority(priority: int, whole_process: bool = False) -> str:
    """Put the calling thread (or, with ``whole_process``, every thread of the process; threads
    started later inherit it) on SCHED_FIFO at ``priority`` (0: leave it), if the system
    allows it (root, CAP_SYS_NICE or an rtprio limit). Returns what it got, for diagnostics.

    For code that sleeps or waits between samples, so that it cannot starve the machine. Two
    uses (docs/plant.md): the sampling thread of the plant, the bridge and the device emulator;
    and, in a simulated realtime graph, the whole control chain (plant, reference, estimator,
    controller), whose load stays near one core. Not the rig graph's chain: its five processes
    tripped the kernel's real-time throttling on two cores and stalled for a third of a second.
    """
    if priority <= 0:
        return 'normal'
    if not hasattr(os, 'sched_setscheduler'):
        return 'normal (no SCHED_FIFO on this system)'
    try:
        tids = [int(t) for t in os.listdir('/proc/self/task')] if whole_process else [0]
        for tid in tids:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError, ValueError):
        return 'normal (SCHED_FIFO not permitted)'
    return f'SCHED_FIFO {priority}' + (' (process)' if whole_process else '')
