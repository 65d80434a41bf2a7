"""What identification reads of a run: the measured angles and the applied voltages.

A record is one bag's ``/trms/measurement`` and ``/trms/applied_command`` aligned by stamp,
nothing else: identification never reads the true state a simulated bag also holds, nor the
run folder's parameter files, so that a study judged against a known truth cannot see it.
Which axis was locked is read from the angles themselves (a locked axis does not move), and
the record is cut into the spans the model can follow: samples without an applied voltage,
and stretches at a mechanical stop, are left out.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trms_common.layout import angles, efforts

from .bag import BagError, read_bag

# The length (s) of the shooting segments the fit cuts a record's spans into; consecutive ones
# are joined by their continuity defects (trms_analysis.idfit), so the length sets the
# conditioning (each segment starts its integration afresh), not the estimate's bias as it did
# while the segments' initial states were free (a1 0.4-0.7 % low with 1 s then).
SEGMENT_S = 1.0

MEASUREMENT, APPLIED = '/trms/measurement', '/trms/applied_command'   # all it reads
LOCK_RANGE_RAD = 5e-3           # an axis whose measured angle spans less did not move
MIN_SECONDS = 2.0               # a shorter record identifies nothing
STOP_MARGIN_RAD = 0.05          # samples this near the default stops are left out
GAP_PERIODS = 1.5               # a stamps' step of this many periods or more: samples lost


class IdentificationError(RuntimeError):
    """Data that cannot be identified from, or a fit that cannot be made; one line."""


@dataclass
class Record:
    """One experiment: angles ``y`` (n, 2) rad, applied voltages ``u`` (n, 2) V over the
    period after each sample, the period ``dt`` (s), the locked axis (``none``, ``pitch``,
    ``yaw``) and the spans ``(start, stop)`` of sample indices the fit may use."""

    name: str
    y: np.ndarray
    u: np.ndarray
    dt: float
    locked: str
    spans: list

    @property
    def t(self) -> np.ndarray:
        """Sample times from the first sample (s)."""
        return np.arange(len(self.y)) * self.dt

    @property
    def free_axes(self) -> tuple:
        """Indices of the axes that moved (0 pitch, 1 yaw)."""
        return tuple(i for i, a in enumerate(('pitch', 'yaw')) if a != self.locked)


def read_record(path, name: str | None = None) -> Record:
    """A :class:`Record` from a bag directory (or .mcap file); IdentificationError, one line,
    for a bag without angles or applied voltages or too short to identify from."""
    path = Path(path)
    try:
        bag = read_bag(path, topics=(MEASUREMENT, APPLIED))
    except BagError as exc:
        raise IdentificationError(str(exc)) from None
    ms, meas = bag.table(MEASUREMENT, angles)
    as_, applied = bag.table(APPLIED, efforts)
    if meas is None or not len(ms):
        raise IdentificationError(f'{path}: no measured angles (/trms/measurement)')
    if applied is None or not len(as_):
        raise IdentificationError(f'{path}: no applied voltages (/trms/applied_command)')
    order = np.argsort(ms, kind='stable')
    ms, meas = np.asarray(ms)[order], np.asarray(meas, dtype=float)[order]
    order = np.argsort(as_, kind='stable')
    as_, applied = np.asarray(as_)[order], np.asarray(applied, dtype=float)[order]
    u = np.full(meas.shape, math.nan)
    idx = np.minimum(np.searchsorted(as_, ms), len(as_) - 1)
    hit = as_[idx] == ms
    u[hit] = applied[idx[hit]]
    return make_record(name or path.name, ms, meas, u)


def sample_period(stamps_ns: np.ndarray, median_ns: float) -> float:
    """The sampling period (ns): the least-squares slope of the samples' stamps against their
    sample numbers, lost samples counted (a step of 1.5 periods or more is its whole number
    of them). Not the median step: a stamp that follows a device's clock through a drift
    bound (the bridge's) steps by a period and the bound's 200 ppm, and back to the least
    transport delay now and then, and that median is the period and the 200 ppm. Nor the
    mean step, which carries the bound's phase at the record's two ends (5-30 ppm on the
    plan's bags, at these data's precision a standard deviation of the fitted rates); the
    slope through every stamp averages the phase out (within 2 ppm on them)."""
    steps = np.diff(stamps_ns)
    periods = np.where(steps < GAP_PERIODS * median_ns, 1, np.round(steps / median_ns))
    index = np.concatenate([[0.0], np.cumsum(periods)])
    t = (stamps_ns - stamps_ns[0]).astype(float)
    x = index - index.mean()
    return float((x * (t - t.mean())).sum() / (x * x).sum())


def make_record(name: str, stamps_ns: np.ndarray, y: np.ndarray, u: np.ndarray) -> Record:
    """A record from stamps (ns), angles and applied voltages (one row per sample)."""
    if len(stamps_ns) < 3:
        raise IdentificationError(f'{name}: {len(stamps_ns)} samples; too short to identify')
    steps = np.diff(stamps_ns)
    period_ns = float(np.median(steps))
    if period_ns <= 0:
        raise IdentificationError(f'{name}: the samples\' stamps do not increase')
    dt = sample_period(np.asarray(stamps_ns, np.int64), period_ns) * 1e-9
    if len(y) * dt < MIN_SECONDS:
        raise IdentificationError(f'{name}: {len(y) * dt:.2f} s of samples; identification '
                                  f'needs at least {MIN_SECONDS:g} s')
    moved = [float(np.nanmax(y[:, i]) - np.nanmin(y[:, i])) > LOCK_RANGE_RAD for i in (0, 1)]
    if not any(moved):
        raise IdentificationError(f'{name}: neither angle moved (by more than '
                                  f'{LOCK_RANGE_RAD:g} rad): nothing was excited')
    locked = 'none' if all(moved) else ('pitch' if not moved[0] else 'yaw')
    usable = np.isfinite(y).all(1) & np.isfinite(u).all(1)
    usable &= np.abs(y[:, 0]) < 1.2 - STOP_MARGIN_RAD
    usable &= np.abs(y[:, 1]) < 3.0 - STOP_MARGIN_RAD
    # a gap in the stamps (a lost sample) ends a span too
    gap = np.concatenate([[False], steps >= GAP_PERIODS * period_ns])
    spans, start = [], None
    for k in range(len(y)):
        if usable[k] and not gap[k] and start is None:
            start = k
        elif start is not None and (not usable[k] or gap[k]):
            spans.append((start, k))
            start = k if usable[k] else None
    if start is not None:
        spans.append((start, len(y)))
    spans = [s for s in spans if (s[1] - s[0]) * dt >= 1.0]
    if not spans:
        raise IdentificationError(f'{name}: no span of a second with angles and applied '
                                  'voltages within the stops')
    return Record(name, np.asarray(y, float), np.asarray(u, float), dt, locked, spans)


def record_of_plant(name: str, plant, u: np.ndarray, dt: float = 1e-3) -> tuple:
    """A record of a simulated experiment: ``plant`` (a :class:`trms_plant.model.TrmsPlant`,
    its own noise and encoders) measured, then stepped, under the voltages ``u`` (n, 2), one
    row per period ``dt``: (record, the plant's true state before each sample (n, 7)). For
    studies and tests with a known truth; identification itself reads bags."""
    y, states = np.empty((len(u), 2)), np.empty((len(u), 7))
    for k in range(len(u)):
        states[k] = plant.x
        y[k] = plant.measure()
        plant.step(k * dt, dt, float(u[k, 0]), float(u[k, 1]))
    stamps = np.arange(len(u), dtype=np.int64) * int(round(dt * 1e9))
    return make_record(name, stamps, y, u), states
