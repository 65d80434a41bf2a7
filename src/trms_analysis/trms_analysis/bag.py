"""Read a recorded bag into arrays (no ROS import).

The MCAP file is scanned record by record (:mod:`.mcapscan`), so a bag whose recorder was
killed (no summary, a torn last chunk) still yields every complete chunk; :class:`Bag` says
whether it was finalized or recovered, and up to when. The TRMS topics are decoded in bulk into
columns (:mod:`.cdr`) and read with the same layout readers the nodes use; any other type is
decoded message by message with the rosbags Jazzy type store. Stamps stay integer nanoseconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from trms_common.layout import angles, efforts, reference_from_msg, state_from_msg, stamp_to_ns

from .bagwriter import typestore
from trms_common.cdr import decode_batch
from .mcapscan import ScanError, scan_mcap
from .rundata import RunData


class BagError(RuntimeError):
    """A bag that cannot be read at all (missing, not a bag, corrupt from the start)."""


@dataclass
class Bag:
    """A bag as read (:func:`read_bag`): each topic's raw messages with their log and publish
    times (ns), its type, and whether the file was finalized or recovered from a truncation."""

    path: Path
    messages: dict = field(default_factory=dict)     # topic -> list of (log_ns, raw bytes)
    publish: dict = field(default_factory=dict)      # topic -> list of publish_ns, alike
    types: dict = field(default_factory=dict)        # topic -> type name
    encodings: dict = field(default_factory=dict)    # topic -> serialization format (cdr)
    files: list = field(default_factory=list)        # the MCAP files read, in order
    compression: set = field(default_factory=set)    # the chunks' compressions ('' none)
    finalized: bool = False
    truncated: bool = False
    reason: str = ''
    _decoded: dict = field(default_factory=dict, repr=False)

    def count(self, topic: str) -> int:
        """The number of messages of ``topic`` (0 if it has none)."""
        return len(self.messages.get(topic, ()))

    @property
    def end_ns(self) -> int | None:
        """The latest log time of any message (ns), None for an empty bag."""
        ends = [m[-1][0] for m in self.messages.values() if m]
        return max(ends) if ends else None

    @property
    def duration_s(self) -> float:
        """From the first to the last recorded message (reception times)."""
        starts = [m[0][0] for m in self.messages.values() if m]
        return (self.end_ns - min(starts)) * 1e-9 if starts else 0.0

    def decoded(self, topic: str):
        """Deserialized messages of ``topic``, in recorded order (rosbags; decoded once)."""
        if topic not in self._decoded:
            ts = typestore()
            msgtype = self.types.get(topic)
            self._decoded[topic] = [ts.deserialize_cdr(raw, msgtype)
                                    for _, raw in self.messages.get(topic, ())]
        return self._decoded[topic]

    def log_ns(self, topic: str) -> np.ndarray:
        """Log times of ``topic``, int64 ns: the recorder's reception times (system clock), or
        in a lockstep bag the simulated time of /clock when they came."""
        return np.array([t for t, _ in self.messages.get(topic, ())], dtype=np.int64)

    def publish_ns(self, topic: str) -> np.ndarray:
        """Publish times of ``topic``, int64 ns: the senders' source timestamps (system
        clock)."""
        return np.array(self.publish.get(topic, ()), dtype=np.int64)

    def batches(self, topic: str) -> list:
        """``topic`` as [(indices, message-shaped columns)], decoded in bulk where the type
        allows and message by message otherwise (each message then is a batch of one)."""
        key = ('batches', topic)
        if key not in self._decoded:
            raws = [raw for _, raw in self.messages.get(topic, ())]
            try:
                got = decode_batch(self.types.get(topic, ''), raws) if raws else []
            except (ValueError, IndexError):
                got = None
            if got is None:
                got = [(np.array([i]), m) for i, m in enumerate(self.decoded(topic))]
            self._decoded[key] = got
        return self._decoded[key]

    def table(self, topic: str, read: Callable) -> tuple:
        """(stamps int64 (m,), values (m, w)) of ``topic`` in recorded order, where
        ``read(msg)`` gives a message's (or a batch's) values."""
        stamps, values, order = [], [], []
        for idx, msg in self.batches(topic):
            n = idx.size
            stamps.append(np.broadcast_to(np.asarray(stamp_to_ns(msg.header.stamp),
                                                     dtype=np.int64), (n,)))
            cols = [np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in read(msg)]
            values.append(np.column_stack(cols) if cols else np.empty((n, 0)))
            order.append(idx)
        if not order:
            return np.empty(0, dtype=np.int64), None
        order = np.argsort(np.concatenate(order), kind='stable')
        return np.concatenate(stamps)[order], np.concatenate(values)[order]


def _mcap_files(path: Path) -> list:
    """The bag's MCAP files in recording order: those its ``metadata.yaml`` lists (a bag that
    rosbag2 split has several), else every ``*.mcap`` of the folder; or the one file given."""
    if path.is_file() and path.suffix == '.mcap':
        return [path]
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
        missing = [f.name for f in files if not f.is_file()]
        if files and len(missing) == len(files):
            raise BagError(f'{path}: no MCAP file in the bag ({", ".join(missing)} missing)')
        if missing:
            raise BagError(f'{path}: files of the bag are missing: {", ".join(missing)}')
    else:
        files = sorted(path.glob('*.mcap'), key=_split_index)
    if not files:
        raise BagError(f'{path}: no MCAP file in the bag')
    return files


def _split_index(f: Path) -> tuple:
    """``bag_10.mcap`` after ``bag_9.mcap`` (rosbag2 numbers a split bag's files)."""
    stem, _, n = f.stem.rpartition('_')
    return (stem, int(n)) if n.isdigit() else (f.stem, -1)


def read_bag(path, progress: Callable[[int, int], None] | None = None,
             topics=None) -> Bag:
    """Every message of the bag's MCAP files (all of a split bag's, in order), recovering what
    a truncated file holds; ``topics``: only these topics' messages (the others' types are
    still listed, with no messages). ``progress(done_bytes, total_bytes)`` is called while
    the files are read."""
    path = Path(path)
    files = _mcap_files(path)
    bag = Bag(path=path)
    total = sum(f.stat().st_size for f in files)
    done = 0
    finalized, torn = True, []
    for file in files:
        report = (lambda d, _t, base=done: progress(base + d, total)) if progress else None
        try:
            scan = scan_mcap(file, report, topics)
        except ScanError as exc:
            raise BagError(f'{file}: not a readable MCAP file ({exc})') from None
        except OSError as exc:
            raise BagError(f'{file}: {exc.strerror}') from None
        done += file.stat().st_size
        bag.files.append(file)
        bag.compression |= scan.compression
        for cid, (topic, sid) in scan.channels.items():
            bag.types[topic] = scan.schemas.get(sid, '')
            bag.encodings[topic] = scan.encodings.get(cid, '')
            bag.messages.setdefault(topic, []).extend(scan.messages.get(cid, ()))
            bag.publish.setdefault(topic, []).extend(scan.publish.get(cid, ()))
        finalized = finalized and scan.finalized
        if scan.torn:
            torn.append(f'{file.name}: {scan.torn}' if len(files) > 1 else scan.torn)
        elif not scan.finalized:
            torn.append(f'{file.name}: no footer' if len(files) > 1 else 'no footer')
    if not bag.types:
        raise BagError(f'{files[0]}: no channels (empty, not a TRMS bag, or torn before any '
                       f'data{": " + "; ".join(torn) if torn else ""})')
    if len(files) > 1:                          # files in order, but a topic may straddle
        for topic, msgs in bag.messages.items():
            order = sorted(range(len(msgs)), key=lambda i: msgs[i][0])
            bag.messages[topic] = [msgs[i] for i in order]
            bag.publish[topic] = [bag.publish[topic][i] for i in order]
    bag.finalized = finalized
    if torn:
        bag.truncated, bag.reason = True, '; '.join(torn)
    return bag


def run_data(bag: Bag) -> RunData:
    """The run's arrays from a bag, aligned on the measurement stamps.

    The messages are read with the same layout readers the nodes use (``trms_common.layout``),
    so a bag and a live run cannot disagree on what a field means.
    """
    meas = bag.table('/trms/measurement', angles)
    if not bag.count('/trms/measurement'):
        raise BagError(f'{bag.path}: no /trms/measurement messages')

    def reference(msg):
        _, now, _, _ = reference_from_msg(msg)
        return now[0][0], now[1][0]

    def table(topic, read, width):
        got = bag.table(topic, read)
        return got if got[1] is not None else (got[0], np.empty((0, width)))

    info = {'bag': str(bag.path), 'finalized': bag.finalized, 'truncated': bag.truncated}
    return RunData.from_series(meas, table('/trms/reference', reference, 2),
                               table('/trms/command', efforts, 2),
                               table('/trms/applied_command', efforts, 2),
                               table('/trms/state/truth', state_from_msg, 7), info,
                               table('/trms/state/estimate', state_from_msg, 7))


def timing(bag: Bag, period_ns: int | None = None) -> dict:
    """Loop timing of a recorded run (:func:`loop_timing`), in the run's mode: the plant's (or
    bridge's) diagnostics say it, with its deadline misses."""
    def stamps(topic):
        s, _ = bag.table(topic, lambda m: ())
        return s

    mode, misses = None, 0
    for d in bag.decoded('/diagnostics'):
        for st in d.status:
            if st.name == 'trms/plant':
                vals = {kv.key: kv.value for kv in st.values}
                mode = vals.get('mode', mode)
                misses = int(vals.get('deadline_misses', 0))
    return loop_timing(stamps('/trms/measurement'), bag.log_ns('/trms/measurement'),
                       stamps('/trms/command'), bag.log_ns('/trms/command'),
                       mode=mode, period_ns=period_ns, deadline_misses=misses,
                       m_wall=bag.publish_ns('/trms/measurement'))


def loop_timing(m_stamp, m_log, c_stamp, c_log, mode: str | None = None,
                period_ns: int | None = None, deadline_misses: int = 0,
                m_wall=None) -> dict:
    """Loop timing from the stamps (``header.stamp``, the sample instant) and reception times
    (the recorder's, on the wall clock) of the measurements and of the commands, each command
    stamped with the sample it answers; ``m_wall``: when each measurement was sent (the wall
    clock; default its reception), which is what a lockstep bag keeps of the wall clock (its
    log times are simulated time).

    - ``realtime``: stamps are on the wall clock too. Latency of a sample = reception of its
      command minus its stamp, as the plant measures it (the recorder receives the command a
      little after the plant does); on time = under one period. ``clock``: which clock.
    - ``lockstep``: stamps are simulated time, so a wall-clock latency means nothing; what the
      run has is its wall time per step (between consecutive measurements as sent),
      the real-time factor over the whole run, and the plant's deadline misses (commands that
      did not come within ``lockstep_timeout``).

    Both: ``gaps`` (samples missing between stamps) and ``deadline_misses``. ``mode`` None
    (a bag without the plant's diagnostics): realtime if the stamps are within a minute of
    the times they were sent, else lockstep.
    """
    m_stamp, m_log = np.asarray(m_stamp, np.int64), np.asarray(m_log, np.int64)
    c_stamp, c_log = np.asarray(c_stamp, np.int64), np.asarray(c_log, np.int64)
    if m_wall is None or len(m_wall) != m_log.size:
        m_wall = m_log
    m_wall = np.asarray(m_wall, np.int64)
    if mode is None:
        near = m_stamp.size and abs(float(np.median(m_wall - m_stamp))) < 60e9
        mode = 'realtime' if near else 'lockstep'
    uniq = np.unique(m_stamp)
    if period_ns is None and uniq.size > 1:
        period_ns = int(np.median(np.diff(uniq)))
    gaps = int(np.sum(np.diff(uniq) > 1.5 * period_ns)) if uniq.size > 1 else 0
    out = {'mode': mode, 'deadline_misses': int(deadline_misses), 'gaps': gaps}
    if mode == 'lockstep':
        wall = np.diff(np.sort(m_wall)).astype(float) * 1e-3
        span = float(m_stamp.max() - m_stamp.min()) if m_stamp.size > 1 else math.nan
        elapsed = float(m_wall.max() - m_wall.min()) if m_wall.size > 1 else math.nan
        out.update({'clock': 'wall clock per step (consecutive measurements, as sent); '
                             'stamps are simulated time',
                    'wall_per_step_p50_us': float(np.percentile(wall, 50)) if wall.size
                    else math.nan,
                    'wall_per_step_p99_us': float(np.percentile(wall, 99)) if wall.size
                    else math.nan,
                    'real_time_factor': span / elapsed if elapsed > 0 else math.nan})
        return out
    lat = np.empty(0)
    if m_stamp.size and c_stamp.size:
        # only the commands that answer a recorded sample
        known = np.isin(c_stamp, uniq)
        lat = (c_log[known] - c_stamp[known]).astype(float) * 1e-3
    out.update({'clock': 'wall clock: command reception minus the sample instant (stamp)',
                'latency_p50_us': float(np.percentile(lat, 50)) if lat.size else math.nan,
                'latency_p99_us': float(np.percentile(lat, 99)) if lat.size else math.nan,
                'latency_max_us': float(lat.max()) if lat.size else math.nan,
                'on_time_fraction': float(np.mean(lat < period_ns * 1e-3))
                if lat.size and period_ns else math.nan})
    return out
