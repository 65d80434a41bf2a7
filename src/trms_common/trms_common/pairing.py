"""Pairing two message streams by stamp, whichever half arrives first (no ROS import).

Lockstep nodes must not depend on the order in which two topics arrive: the controller pairs a
state with the reference of the same stamp, the estimator a measurement with the voltage applied
over the period before it. Each half that finds its partner completes the pair; the other waits,
up to ``limit`` of them (the oldest is dropped beyond that).
"""
from __future__ import annotations

from .config import ConfigError


class StampPairing:
    """Two streams paired by stamp, whichever half comes first (see the module)."""
    def __init__(self, limit: int = 1000):
        self.limit = limit
        self._waiting = ({}, {})          # left halves, right halves, by stamp

    def _offer(self, side: int, stamp: int, value):
        other = self._waiting[1 - side].pop(stamp, None)
        if other is not None:
            return other
        mine = self._waiting[side]
        mine[stamp] = value
        if len(mine) > self.limit:
            mine.pop(next(iter(mine)))
        return None

    def left(self, stamp: int, value):
        """Offer a left half; returns the matching right half, or None (then it waits)."""
        return self._offer(0, stamp, value)

    def right(self, stamp: int, value):
        """Offer a right half; returns the matching left half, or None (then it waits)."""
        return self._offer(1, stamp, value)

    @property
    def waiting_left(self) -> int:
        """Left halves still waiting for their partner."""
        return len(self._waiting[0])


def sync_mode(node, value: str) -> str:
    """``exact`` (pair inputs by stamp: lockstep), ``latest`` (newest input: realtime), or
    ``auto``: exact when the node runs on sim time."""
    if value == 'auto':
        return 'exact' if node.get_parameter('use_sim_time').value else 'latest'
    if value not in ('exact', 'latest'):
        raise ConfigError(f'sync: expected exact, latest or auto, got {value!r}')
    return value
