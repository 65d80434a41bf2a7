"""Read a recorded bag into arrays (no ROS import: the ``mcap`` and ``rosbags`` libraries).

The MCAP file is read as a stream of records, so a bag whose recorder was killed (no summary,
a torn last chunk) still yields every complete chunk; :class:`Bag` says whether it was
finalized or recovered, and up to when. Messages are decoded from CDR with the rosbags Jazzy
type store. Stamps stay integer nanoseconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import StreamReader

from trms_control.reference import reference_from_msg
from trms_plant.layout import angles, efforts, state_from_msg, stamp_to_ns

from .bagwriter import typestore
from .rundata import RunData


class BagError(RuntimeError):
    """A bag that cannot be read at all (missing, not a bag, corrupt from the start)."""


@dataclass
class Bag:
    path: Path
    messages: dict = field(default_factory=dict)     # topic -> list of (log_ns, raw bytes)
    types: dict = field(default_factory=dict)        # topic -> type name
    finalized: bool = False
    truncated: bool = False
    reason: str = ''
    _decoded: dict = field(default_factory=dict, repr=False)

    def count(self, topic: str) -> int:
        return len(self.messages.get(topic, ()))

    @property
    def end_ns(self) -> int | None:
        ends = [m[-1][0] for m in self.messages.values() if m]
        return max(ends) if ends else None

    def decoded(self, topic: str):
        """Deserialized messages of ``topic``, in recorded order (decoded once, then kept)."""
        if topic not in self._decoded:
            ts = typestore()
            msgtype = self.types.get(topic)
            self._decoded[topic] = [ts.deserialize_cdr(raw, msgtype)
                                    for _, raw in self.messages.get(topic, ())]
        return self._decoded[topic]


def _mcap_file(path: Path) -> Path:
    if path.is_file() and path.suffix == '.mcap':
        return path
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    meta = path / 'metadata.yaml'
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
            files = [path / f for f in info['relative_file_paths']]
        except (yaml.YAMLError, KeyError, TypeError) as exc:
            why = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise BagError(f'{meta}: not a rosbag2 metadata file ({why})') from None
        if info.get('storage_identifier') != 'mcap':
            raise BagError(f'{path}: storage {info.get("storage_identifier")!r}, not mcap')
    else:
        files = sorted(path.glob('*.mcap'))
    if not files or not files[0].is_file():
        raise BagError(f'{path}: no MCAP file in the bag')
    return files[0]


def read_bag(path) -> Bag:
    """Every message of the bag's MCAP file, recovering what a truncated file holds."""
    path = Path(path)
    file = _mcap_file(path)
    bag = Bag(path=path)
    channels, schemas = {}, {}
    try:
        fh = file.open('rb')
    except OSError as exc:
        raise BagError(f'{file}: {exc.strerror}') from None
    with fh:
        try:
            for rec in StreamReader(fh, skip_magic=False).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec.name
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec.topic
                    bag.types[rec.topic] = schemas.get(rec.schema_id, '')
                    bag.messages.setdefault(rec.topic, [])
                elif isinstance(rec, Message):
                    topic = channels.get(rec.channel_id)
                    if topic is not None:
                        bag.messages[topic].append((rec.log_time, rec.data))
                elif isinstance(rec, Footer):
                    bag.finalized = True
                elif isinstance(rec, Chunk):
                    pass
        except (McapError, EOFError, ValueError, OSError, IndexError, KeyError) as exc:
            if not channels:
                raise BagError(f'{file}: not a readable MCAP file ({type(exc).__name__})') \
                    from None
            bag.truncated, bag.reason = True, f'{type(exc).__name__}: {exc}'
    if not bag.finalized and not bag.truncated:
        bag.truncated, bag.reason = True, 'no footer'
    if not channels:
        raise BagError(f'{file}: no channels (empty or not a TRMS bag)')
    return bag


def run_data(bag: Bag) -> RunData:
    """The run's arrays from a bag, aligned on the measurement stamps.

    The messages are read with the same layout readers the nodes use (``trms_plant.layout``,
    ``trms_control.reference``), so a bag and a live run cannot disagree on what a field means.
    """
    def rows(topic, read):
        return [(stamp_to_ns(m.header.stamp),) + tuple(read(m)) for m in bag.decoded(topic)]

    meas = rows('/trms/measurement', angles)
    if not meas:
        raise BagError(f'{bag.path}: no /trms/measurement messages')
    refs = []
    for m in bag.decoded('/trms/reference'):
        stamp, now, _, _ = reference_from_msg(m)
        refs.append((stamp, now[0][0], now[1][0]))
    info = {'bag': str(bag.path), 'finalized': bag.finalized, 'truncated': bag.truncated}
    return RunData.from_records(meas, refs, rows('/trms/command', efforts),
                                rows('/trms/applied_command', efforts),
                                rows('/trms/state/truth', state_from_msg), info,
                                rows('/trms/state/estimate', state_from_msg))


def timing(bag: Bag, period_ns: int | None = None) -> dict:
    """Loop timing from reception times: measurement stamp -> command arrival, and gaps.

    The latency of a sample is the recorder's reception time of the command minus that of the
    measurement it answers (matched by stamp); on time means before the next sample was taken.
    """
    rows = zip(bag.messages.get('/trms/measurement', []), bag.decoded('/trms/measurement'))
    meas = {stamp_to_ns(m.header.stamp): t for (t, _), m in rows}
    lat = []
    for (t, _), m in zip(bag.messages.get('/trms/command', []), bag.decoded('/trms/command')):
        s = stamp_to_ns(m.header.stamp)
        if s in meas:
            lat.append(t - meas[s])
    stamps = np.array(sorted(meas), dtype=np.int64)
    if period_ns is None and stamps.size > 1:
        period_ns = int(np.median(np.diff(stamps)))
    lat = np.array(lat, dtype=float) * 1e-3
    gaps = int(np.sum(np.diff(stamps) > 1.5 * period_ns)) if stamps.size > 1 else 0
    out = {'latency_p50_us': float(np.percentile(lat, 50)) if lat.size else math.nan,
           'latency_p99_us': float(np.percentile(lat, 99)) if lat.size else math.nan,
           'latency_max_us': float(lat.max()) if lat.size else math.nan,
           'on_time_fraction': float(np.mean(lat < period_ns * 1e-3)) if lat.size else math.nan,
           'deadline_misses': 0, 'gaps': gaps}
    for d in bag.decoded('/diagnostics'):
        for st in d.status:
            if st.name == 'trms/plant':
                vals = {kv.key: kv.value for kv in st.values}
                out['deadline_misses'] = int(vals.get('deadline_misses', 0))
    return out
