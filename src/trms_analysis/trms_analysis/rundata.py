"""The arrays of one run, whichever way it ran (graph, in-process engine, later a bag).

One row per plant sample, matched by stamp. ``write_csv`` and ``summary`` are what ``trms run``
and ``trms sim`` write, so the two produce the same files.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

STATE = ('pitch', 'pitch_rate', 'yaw', 'yaw_rate', 'tau1', 'tau2', 'cross_reaction')
COLUMNS = (('stamp_ns', 'pitch_meas', 'yaw_meas', 'pitch_ref', 'yaw_ref', 'u1_cmd', 'u2_cmd',
            'u1_applied', 'u2_applied') + STATE + tuple('est_' + s for s in STATE))


def series(rows, width: int) -> tuple:
    """(stamps int64 (m,), values float (m, width)) from (stamp_ns, values...) tuples."""
    stamps = np.array([r[0] for r in rows], dtype=np.int64)
    values = np.array([r[1:] for r in rows], dtype=float).reshape(-1, width)
    return stamps, values


def _align(stamps: np.ndarray, ser: tuple, exact: bool = True) -> np.ndarray:
    """Rows of ``ser`` at ``stamps``: the last one with that stamp (``exact``) or the newest
    at or before it; NaN where there is none."""
    s, v = ser
    out = np.full((stamps.size, v.shape[1]), math.nan)
    if s.size == 0:
        return out
    order = np.argsort(s, kind='stable')
    s, v = s[order], v[order]
    idx = np.searchsorted(s, stamps, side='right') - 1
    ok = idx >= 0
    if exact:
        ok &= s[np.maximum(idx, 0)] == stamps
    out[ok] = v[idx[ok]]
    return out


@dataclass
class RunData:
    """Arrays of shape (n,), (n, 2) or (n, 7); NaN where a topic had no message."""

    stamp_ns: np.ndarray
    measurement: np.ndarray
    reference: np.ndarray
    command: np.ndarray
    applied: np.ndarray
    truth: np.ndarray
    info: dict = field(default_factory=dict)
    estimate: np.ndarray | None = None

    def __post_init__(self):
        if self.estimate is None:
            self.estimate = np.full((self.stamp_ns.size, 7), math.nan)

    @property
    def t(self) -> np.ndarray:
        """Time from the first sample (s)."""
        return (self.stamp_ns - self.stamp_ns[0]) * 1e-9 if self.stamp_ns.size else self.stamp_ns

    def __len__(self) -> int:
        return int(self.stamp_ns.size)

    @classmethod
    def from_records(cls, measurements, references, commands, applied, truth,
                     info=None, estimates=()) -> 'RunData':
        """From lists of (stamp_ns, values...) tuples; see :meth:`from_series`."""
        return cls.from_series(*(series(rows, w) for rows, w in (
            (measurements, 2), (references, 2), (commands, 2), (applied, 2), (truth, 7))),
            info, series(estimates, 7))

    @classmethod
    def from_series(cls, measurements, references, commands, applied, truth,
                    info=None, estimates=None) -> 'RunData':
        """From (stamps int64 (m,), values (m, w)) pairs, aligned on the measurement stamps.

        Commands, applied voltages and states carry the measurement's stamp and are matched
        exactly (the last one wins if a stamp repeats); references are matched as of the sample
        (the newest at or before it), since in realtime the reference node stamps with its own
        timer.
        """
        stamps, meas = measurements
        est = estimates if estimates is not None else series((), 7)
        return cls(stamps, meas, _align(stamps, references, exact=False),
                   _align(stamps, commands), _align(stamps, applied), _align(stamps, truth),
                   dict(info or {}), _align(stamps, est))

    @property
    def has_truth(self) -> bool:
        """True state recorded for every sample (simulation); a rig run has measurements only."""
        return bool(np.isfinite(self.truth[:, [0, 2]]).all())

    def angles(self) -> np.ndarray:
        """(n, 2) angles to judge tracking by: the true ones if recorded, else the measured."""
        return self.truth[:, [0, 2]] if self.has_truth else self.measurement

    def complete(self) -> np.ndarray:
        """Rows where reference, applied voltage and the judged angles are all known."""
        return (np.isfinite(self.reference).all(1) & np.isfinite(self.applied).all(1)
                & np.isfinite(self.angles()).all(1))

    def write_csv(self, path: Path) -> None:
        """Every sample as a row of ``trajectory.csv`` (:data:`COLUMNS`)."""
        with Path(path).open('w', newline='') as fh:
            w = csv.writer(fh)
            w.writerow(COLUMNS)
            for i in range(len(self)):
                w.writerow([int(self.stamp_ns[i]), *self.measurement[i], *self.reference[i],
                            *self.command[i], *self.applied[i], *self.truth[i],
                            *self.estimate[i]])
