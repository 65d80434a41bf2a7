"""What a replay publishes, and when (no ROS import).

A :class:`Playlist` is the bag's messages of the chosen topics, merged in recorded order, each
with its offset from the first one. Played at ``rate``, the message at offset t goes out at
wall time t / rate after the start. The offsets are the run's own time: in a lockstep bag (it
has a ``/clock``) the simulated time in force when the message was recorded, so the replay's
pace does not depend on how fast the recording machine stepped (a container steps at twice
real time or more); otherwise the recorded reception times.

``/clock``: the bag's own ``/clock`` (a lockstep run records the plant's) is replayed as it is;
a bag without one (a realtime or rig run) gets a ``/clock`` synthesised from the measurement
stamps, sent just before each measurement. Nodes on sim time thus see the recorded sample
instants either way.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np

from .bag import Bag, BagError

CLOCK = '/clock'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'
MEASUREMENT = '/trms/measurement'
_CDR_LE = b'\x00\x01\x00\x00'


_CLOCK = struct.Struct('<iI')       # rosgraph_msgs/Clock after the CDR header: sec, nanosec


def clock_cdr(stamp_ns: int) -> bytes:
    """A serialized ``rosgraph_msgs/Clock`` at ``stamp_ns``."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return _CDR_LE + _CLOCK.pack(sec, nsec)


def clock_ns(raw: bytes) -> int:
    """The time a serialized ``rosgraph_msgs/Clock`` carries, ns (:func:`clock_cdr`'s inverse)."""
    sec, nsec = _CLOCK.unpack_from(raw, 4)
    return sec * 1_000_000_000 + nsec


@dataclass
class Playlist:
    """A bag's messages in replay order: their offsets from the first (ns), topics and CDR
    payloads, and each topic's type."""
    offsets_ns: np.ndarray                      # (n,) int64, non-decreasing
    topics: list                                # (n,) topic of each message
    payloads: list                              # (n,) serialized CDR
    types: dict = field(default_factory=dict)   # topic -> type name

    def __len__(self) -> int:
        return len(self.payloads)

    @property
    def duration_s(self) -> float:
        """The recorded span (s): the last message's offset."""
        return float(self.offsets_ns[-1]) * 1e-9 if len(self) else 0.0

    def due(self, start: int, elapsed_ns: float, rate: float) -> int:
        """Index after the last message due ``elapsed_ns`` into a replay at ``rate``."""
        return max(start, int(np.searchsorted(self.offsets_ns, elapsed_ns * rate,
                                              side='right')))

    @classmethod
    def from_bag(cls, bag: Bag, topics=None, clock: str = 'bag') -> 'Playlist':
        """``topics``: the topics to replay (None: every recorded one). ``clock``: 'bag'
        (replay or synthesise ``/clock``) or 'none'."""
        if clock not in ('bag', 'none'):
            raise ValueError(f'clock: expected bag or none, got {clock!r}')
        recorded = [t for t in bag.messages if bag.messages[t]]
        chosen = list(recorded if topics is None else topics)
        missing = [t for t in chosen if t not in recorded]
        if missing:
            raise BagError(f'{bag.path}: nothing recorded on {", ".join(missing)} '
                           f'(recorded: {", ".join(recorded)})')
        if clock == 'none':
            chosen = [t for t in chosen if t != CLOCK]
        # (log_ns, sent_ns, order, topic, payload). Messages logged at one instant (a lockstep
        # bag logs by /clock: a sample's clock, measurement, command... at the same time) go
        # in the order they were sent, so that a sample's /clock comes before the sample.
        rows = []
        for rank, topic in enumerate(chosen):
            sent = bag.publish.get(topic) or [t for t, _ in bag.messages[topic]]
            rows += [(t, s, rank, topic, raw)
                     for (t, raw), s in zip(bag.messages[topic], sent)]
        types = {t: bag.types[t] for t in chosen}
        if clock == 'bag' and CLOCK not in chosen and MEASUREMENT in chosen:
            if bag.count(CLOCK):
                sent = bag.publish.get(CLOCK) or [t for t, _ in bag.messages[CLOCK]]
                rows += [(t, s, -1, CLOCK, raw)
                         for (t, raw), s in zip(bag.messages[CLOCK], sent)]
            else:
                stamps, _ = bag.table(MEASUREMENT, lambda m: ())
                sent = bag.publish.get(MEASUREMENT) or [t for t, _ in bag.messages[MEASUREMENT]]
                rows += [(t, s - 1, -1, CLOCK, clock_cdr(st))
                         for (t, _), s, st in zip(bag.messages[MEASUREMENT], sent,
                                                  stamps.tolist())]
            types[CLOCK] = CLOCK_TYPE
        rows.sort(key=lambda r: (r[0], r[1], r[2]))
        if not rows:
            raise BagError(f'{bag.path}: nothing to replay')
        log = np.array([r[0] for r in rows], dtype=np.int64)
        pace = sim_time(bag, log)
        return cls(pace - pace[0], [r[3] for r in rows], [r[4] for r in rows], types)


def sim_time(bag: Bag, log_ns: np.ndarray) -> np.ndarray:
    """For reception times ``log_ns``: the last recorded ``/clock`` value at each (the first
    one before it), or ``log_ns`` itself for a bag without ``/clock``."""
    if not bag.count(CLOCK):
        return log_ns
    clock_log = np.array([t for t, _ in bag.messages[CLOCK]], dtype=np.int64)
    stamps = np.array([clock_ns(raw) for _, raw in bag.messages[CLOCK]], dtype=np.int64)
    idx = np.maximum(np.searchsorted(clock_log, log_ns, side='right') - 1, 0)
    return np.maximum.accumulate(stamps[idx])
