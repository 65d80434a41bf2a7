"""Loop-latency statistics kept by a realtime loop itself (no ROS).

The latency of a sample is the time from its sampling instant (its stamp) to the arrival of
the command that answers it; on time means before the next sample. A histogram of 10 us bins
up to 50 ms keeps the cost per command constant and the memory small over any run length;
percentiles are read to the bin (10 us), the maximum exactly.
"""
from __future__ import annotations

import math

import numpy as np

BIN_NS = 10_000
BINS = 5_000                   # 50 ms; later arrivals land in the last bin


class LatencyStats:
    def __init__(self, period_ns: int):
        self.period_ns = int(period_ns)
        self.reset()

    def reset(self) -> None:
        self.counts = np.zeros(BINS + 1, dtype=np.int64)
        self.n = 0
        self.on_time = 0
        self.max_ns = 0

    def add(self, latency_ns: int) -> None:
        if latency_ns < 0:
            latency_ns = 0
        self.counts[min(latency_ns // BIN_NS, BINS)] += 1
        self.n += 1
        if latency_ns < self.period_ns:
            self.on_time += 1
        if latency_ns > self.max_ns:
            self.max_ns = latency_ns

    def percentile_us(self, q: float) -> float:
        """Upper edge of the bin holding the q-th percentile (us); NaN before any sample."""
        if not self.n:
            return math.nan
        rank = math.ceil(q / 100.0 * self.n)
        i = int(np.searchsorted(np.cumsum(self.counts), max(rank, 1)))
        return min((i + 1) * BIN_NS, max(self.max_ns, BIN_NS)) * 1e-3

    def summary(self) -> dict:
        return {'latency_p50_us': self.percentile_us(50), 'latency_p99_us': self.percentile_us(99),
                'latency_max_us': self.max_ns * 1e-3 if self.n else math.nan,
                'on_time_fraction': self.on_time / self.n if self.n else math.nan,
                'answered': self.n}
