"""Encoder counts <-> angles, and zeroing at rest (no ROS).

angle = sign * (counts - offset) * 2 pi / counts_per_turn, per axis. ``offset`` is the count
at the model's zero: pitch zero is the beam hanging at rest (the rig's natural rest; the
seed model's equilibrium at 0 V), yaw zero is wherever the lab chooses (usually the centre of
the yaw range). :meth:`AxisCalibration.zeroed` takes a window of counts recorded at rest and
returns the calibration whose offset is their median, after checking that the beam really was
still.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

from trms_common.config import ConfigError


@dataclass(frozen=True)
class AxisCalibration:
    """One encoder's calibration: counts per turn, direction (1 or -1) and the count at the
    model's zero (the beam hanging at rest)."""
    counts_per_turn: int = 4096
    sign: int = 1
    offset: int = 0

    def __post_init__(self):
        if isinstance(self.counts_per_turn, bool) or not isinstance(self.counts_per_turn, int) \
                or self.counts_per_turn <= 0:
            raise ConfigError(f'counts_per_turn: expected an integer > 0, got '
                              f'{self.counts_per_turn!r}')
        if self.sign not in (1, -1):
            raise ConfigError(f'sign: expected 1 or -1, got {self.sign!r}')
        if isinstance(self.offset, bool) or not isinstance(self.offset, int):
            raise ConfigError(f'offset: expected an integer count, got {self.offset!r}')

    @property
    def rad_per_count(self) -> float:
        """The encoder's resolution (rad per count)."""
        return 2.0 * math.pi / self.counts_per_turn

    def angle(self, counts: int) -> float:
        """The angle (rad) the encoder's ``counts`` stand for."""
        return self.sign * (counts - self.offset) * self.rad_per_count

    def counts(self, angle: float) -> int:
        """The count an ideal encoder shows at ``angle`` (the device emulator's side)."""
        return int(math.floor(angle / self.rad_per_count * self.sign + 0.5)) + self.offset

    def zeroed(self, rest_counts: Sequence[int], tolerance_counts: int = 2) -> 'AxisCalibration':
        """This calibration with ``offset`` = median of counts recorded at rest. Refused when
        they spread over more than ``tolerance_counts`` (the beam was moving)."""
        if not rest_counts:
            raise ConfigError('zeroing: no samples recorded at rest')
        spread = max(rest_counts) - min(rest_counts)
        if spread > tolerance_counts:
            raise ConfigError(f'zeroing: the beam moved ({spread} counts over the window, '
                              f'tolerance {tolerance_counts}); wait until it is still')
        ordered = sorted(rest_counts)
        return replace(self, offset=int(ordered[len(ordered) // 2]))


@dataclass(frozen=True)
class Calibration:
    """Both encoders' calibrations (the bridge's ``<axis>_*`` parameters)."""
    pitch: AxisCalibration = AxisCalibration()
    yaw: AxisCalibration = AxisCalibration()

    def angles(self, pitch_counts: int, yaw_counts: int) -> tuple:
        """(pitch, yaw) in rad from the two encoders' counts."""
        return self.pitch.angle(pitch_counts), self.yaw.angle(yaw_counts)

    @classmethod
    def from_mapping(cls, data: dict | None, where: str = 'calibration') -> 'Calibration':
        """``{pitch: {counts_per_turn, sign, offset}, yaw: {...}}`` (every key optional)."""
        data = dict(data or {})
        unknown = set(data) - {'pitch', 'yaw'}
        if unknown:
            raise ConfigError(f'{where}: unknown key(s) {", ".join(sorted(unknown))}')
        axes = {}
        for axis in ('pitch', 'yaw'):
            spec = dict(data.get(axis) or {})
            bad = set(spec) - {'counts_per_turn', 'sign', 'offset'}
            if bad:
                raise ConfigError(f'{where}.{axis}: unknown key(s) {", ".join(sorted(bad))}')
            try:
                axes[axis] = AxisCalibration(**spec)
            except ConfigError as exc:
                raise ConfigError(f'{where}.{axis}: {exc}') from None
        return cls(**axes)
