"""A rosbag2 directory of MCAP files, written from serialized messages (no ROS import).

Layout: ``<bag>/metadata.yaml`` (rosbag2 version 9, storage ``mcap``) and
``<bag>/<bag>_0.mcap``, ``<bag>/<bag>_1.mcap``, ... (a new file once the open one holds
``max_file_bytes`` or spans ``max_file_ns``, as rosbag2's ``--max-bag-size`` and
``--max-bag-duration`` split a bag; one file without them). Each file is complete in itself:
profile ``ros2``, ``ros2msg`` schemas, ``cdr`` channels (every topic seen so far) with their
``offered_qos_profiles`` and ``topic_type_hash`` in the channel metadata, and a ``rosbag2``
metadata record with the distribution and the bag's metadata, as rosbag2's MCAP storage writes
them; Jazzy's ``ros2 bag``, Foxglove, the ``rosbags`` library and the ``mcap`` library read it.
Chunks may be compressed (``compression='zstd'`` or ``'lz4'``).

Crash safety: chunks are small (``chunk_size``) and :meth:`flush` forces the open chunk out and
flushes the file; the recorder calls it at least once a second. A chunk ends in :meth:`write`
once it holds ``chunk_size`` bytes, or, with ``chunk_ends='caller'``, when the caller says so
(:meth:`end_chunk`, when :attr:`chunk_full`): ending a chunk costs a few hundred microseconds,
which a recorder in a realtime process schedules between two samples. A killed writer leaves an
MCAP file without its summary section, whose complete chunks a streaming reader still recovers
(:mod:`trms_analysis.bag`). ``metadata.yaml`` is written at open (with no counts) and again,
complete, at :meth:`close` (and at each split).

Bounded memory for any length of run: the ``mcap`` library keeps an index record per chunk
until the file's summary is written (about 0.9 kB each as Python objects: some 20 kB a second
for a 1 kHz graph's 22 chunks); here each goes, serialized, to a temporary file beside the bag
(:class:`~trms_analysis.mcapchunks.SpilledIndexes`, 0.1-0.2 kB each, on disk) and comes back
once, as bytes, into the summary. What memory the writer holds is then the open chunk's and
the topics'.
"""
from __future__ import annotations

import os
import struct
import threading
from pathlib import Path
from typing import NamedTuple

import yaml
from mcap.records import Opcode
from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_typestore

from .filesync import FileSyncer
from .mcapchunks import OpenChunk, SpilledIndexes
from .mcapscan import MAGIC

_TYPESTORE = None


def typestore():
    """The Jazzy message definitions (rosbags' built-in store), loaded once."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


# rmw's RMW_DURATION_INFINITE (INT64_MAX ns), which rosbag2 writes for an unlimited duration
INFINITE_NS = 2 ** 63 - 1


def qos_duration(ns: int) -> dict:
    """A QoS duration in rosbag2's form (``sec``, ``nsec``)."""
    return {'sec': int(ns) // 1_000_000_000, 'nsec': int(ns) % 1_000_000_000}


def qos_profile(history='keep_last', depth=10, reliability='reliable', durability='volatile',
                deadline_ns=INFINITE_NS, lifespan_ns=INFINITE_NS, liveliness='automatic',
                lease_ns=INFINITE_NS, avoid_ros_namespace_conventions=False) -> dict:
    """One offered QoS profile in rosbag2's version 9 form (policies by their rmw names)."""
    return {'history': history, 'depth': int(depth), 'reliability': reliability,
            'durability': durability, 'deadline': qos_duration(deadline_ns),
            'lifespan': qos_duration(lifespan_ns), 'liveliness': liveliness,
            'liveliness_lease_duration': qos_duration(lease_ns),
            'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions)}


def qos_dicts(**policies) -> list:
    """The offers of a topic with one publisher (see :func:`qos_profile`)."""
    return [qos_profile(**policies)]


# What ends a file whose writer stopped early: MCAP's data end (a data section CRC of 0: not
# computed), a footer without a summary (summary start, summary offset start, summary CRC,
# all 0) and the closing magic.
_END_OF_DATA = (struct.pack('<BQI', Opcode.DATA_END, 4, 0)
                + struct.pack('<BQQQI', Opcode.FOOTER, 20, 0, 0, 0) + MAGIC)


class _Written(NamedTuple):
    """What the open file holds up to its last complete chunk: the messages per topic (the
    bag's, every file), the file's count and last log time, the bag's last log time."""
    topic_counts: dict
    file_count: int
    file_end_ns: int | None
    end_ns: int | None


class BagWriter:
    """Write serialized (CDR) messages to a new rosbag2/MCAP directory.

    Parameters
    ----------
    path : path-like
        The bag directory; must not exist yet.
    chunk_size : int
        Chunk size in bytes; small chunks lose little on a crash, and take less time to end.
    chunk_ends : str
        ``'auto'``: a write ends the chunk once it is full; ``'caller'``: the caller ends it
        (:meth:`end_chunk`), and a write only once it holds ``CHUNK_HARD_LIMIT`` times the size.
    compression : str
        Chunk compression: ``'none'``, ``'zstd'`` or ``'lz4'``.
    max_file_bytes, max_file_ns : int
        Split: a new file once the open one holds this many bytes or spans this long (from its
        first message's log time to the latest), checked as each chunk ends; 0: never.
    """

    CHUNK_HARD_LIMIT = 4
    # The MCAP record of a message: opcode, length, channel, sequence, two times.
    MESSAGE_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8

    COMPRESSION = {'none': CompressionType.NONE, 'zstd': CompressionType.ZSTD,
                   'lz4': CompressionType.LZ4}

    def __init__(self, path, chunk_size: int = 64 * 1024, chunk_ends: str = 'auto',
                 compression: str = 'none', max_file_bytes: int = 0, max_file_ns: int = 0):
        if chunk_ends not in ('auto', 'caller'):
            raise ValueError(f"chunk_ends: 'auto' or 'caller', got {chunk_ends!r}")
        if compression not in self.COMPRESSION:
            raise ValueError(f'compression: one of {", ".join(self.COMPRESSION)}, got '
                             f'{compression!r}')
        if max_file_bytes < 0 or max_file_ns < 0:
            raise ValueError('max_file_bytes, max_file_ns: expected >= 0 (0: no split)')
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f'{self.path} exists; a bag is never overwritten')
        self.path.mkdir(parents=True)
        # The chunks are ended here (the library's own size check would end them in the middle
        # of a write, whenever): its limit is set out of reach.
        self.chunk_size = int(chunk_size)
        self._end_at = self.chunk_size * (1 if chunk_ends == 'auto' else self.CHUNK_HARD_LIMIT)
        self._open_bytes = 0
        self.compression = compression
        self.max_file_bytes, self.max_file_ns = int(max_file_bytes), int(max_file_ns)
        self.topics = {}            # name -> dict(channel, type, qos, count)
        self._schemas = {}          # message type -> schema id (the open file's)
        self._types = {}            # message type -> (definition, type hash): see prepare()
        self.start_ns = None
        self.end_ns = None
        self.closed = False
        self.stopped = ''           # why writing stopped early (abandon()), if it did
        self.files = []             # per file: dict(path, start_ns, end_ns, count)
        self._syncer = None             # the fsync thread, started by the first flush
        self._closers = []              # threads closing the files split off
        self._open_file()
        self._write_metadata()

    def _open_file(self) -> None:
        """The next MCAP file, with the schemas and channels of every topic registered so far."""
        name = f'{self.path.name}_{len(self.files)}.mcap'
        self.files.append({'path': name, 'start_ns': None, 'end_ns': None, 'count': 0})
        self._fh = open(self.path / name, 'wb')
        self._writer = Writer(self._fh, chunk_size=1 << 62,
                              compression=self.COMPRESSION[self.compression])
        # The library writes the file's structure (header, schemas, channels, chunk records,
        # compression, message indexes, summary); the messages go into the open chunk by the
        # fast path, which takes the place of the library's chunk builder and keeps its
        # statistics, and the chunk indexes go to disk. Those three are private (mcap 1.6,
        # pinned in constraints.txt): checked here, and the fast path's file against the
        # library's own in the tests.
        internals = vars(self._writer)
        for attr in ('_Writer__chunk_builder', '_Writer__statistics', '_Writer__chunk_indices'):
            if attr not in internals:
                self._fh.close()
                raise RuntimeError(
                    f'mcap {_mcap_version()}: its Writer no longer has {attr[8:]}, which the '
                    'bag writer\'s fast path replaces; install the pinned mcap (constraints.txt) '
                    'or update trms_analysis.bagwriter')
        self._chunk = self._writer._Writer__chunk_builder = OpenChunk()
        self._writer._Writer__chunk_indices = SpilledIndexes(self.path)
        self._stats = self._writer._Writer__statistics
        self._writer.start(profile='ros2', library='trms_analysis')
        self._schemas = {}
        for topic in self.topics.values():
            self._register(topic)
        self._good = 0              # the open file's bytes up to its last complete chunk
        self._written = self._written_now()

    def _register(self, t: dict) -> None:
        """Topic ``t``'s schema (once per file) and channel into the open file."""
        msgtype = t['type']
        if msgtype not in self._schemas:
            self._schemas[msgtype] = self._writer.register_schema(
                name=msgtype, encoding='ros2msg', data=self._types[msgtype][0])
        t['channel'] = self._writer.register_channel(
            topic=t['name'], message_encoding='cdr', schema_id=self._schemas[msgtype],
            metadata={'offered_qos_profiles': _qos_yaml(t['qos']),
                      'topic_type_hash': t['hash']})

    def prepare(self, msgtype: str) -> tuple:
        """``msgtype``'s definition (bytes, as the schema stores it) and type hash, worked out
        once. What takes the time in :meth:`add_topic` (the message store, 60 ms to load; a
        definition and a hash, 0.1-0.3 ms each): a recorder prepares its types before the run,
        so a topic's first message does not wait for them."""
        known = self._types.get(msgtype)
        if known is None:
            store = typestore()
            msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
            known = self._types[msgtype] = (msgdef.encode(), store.hash_rihs01(msgtype))
        return known

    def add_topic(self, name: str, msgtype: str, qos: list | None = None) -> None:
        """Register a topic (``msgtype`` like ``sensor_msgs/msg/JointState``) with the QoS
        profiles its publishers offered (one per publisher; none known: an empty list)."""
        if name in self.topics:
            return
        _, type_hash = self.prepare(msgtype)
        t = self.topics[name] = {'name': name, 'channel': None, 'type': msgtype,
                                 'qos': list(qos) if qos is not None else [], 'count': 0,
                                 'hash': type_hash}
        self._register(t)

    def write(self, topic: str, log_time_ns: int, data: bytes, publish_time_ns: int | None = None
              ) -> None:
        """Write one serialized message of ``topic`` (CDR bytes) at ``log_time_ns``
        (``publish_time_ns``: its publication, the log time by default)."""
        t = self.topics[topic]
        channel = t['channel']
        self._chunk.add(channel, t['count'], log_time_ns, publish_time_ns or log_time_ns, data)
        t['count'] += 1
        st = self._stats            # what the library's add_message keeps for the summary
        if st.message_count == 0 or log_time_ns < st.message_start_time:
            st.message_start_time = log_time_ns
        if log_time_ns > st.message_end_time:
            st.message_end_time = log_time_ns
        st.channel_message_counts[channel] += 1
        st.message_count += 1
        self._open_bytes += len(data) + self.MESSAGE_OVERHEAD
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = log_time_ns
        f = self.files[-1]
        f['count'] += 1
        if f['start_ns'] is None or log_time_ns < f['start_ns']:
            f['start_ns'] = log_time_ns
        if f['end_ns'] is None or log_time_ns > f['end_ns']:
            f['end_ns'] = log_time_ns
        if self._open_bytes >= self._end_at:
            self.end_chunk()

    @property
    def chunk_full(self) -> bool:
        """The open chunk holds ``chunk_size`` bytes or more (``chunk_ends='caller'``: time
        to call :meth:`end_chunk`)."""
        return self._open_bytes >= self.chunk_size

    def end_chunk(self) -> None:
        """Write the open chunk (and its message indexes) to the file (compressed, if the bag
        is); then, if the file is due to split, go on in the next one."""
        if self._write_chunk() and self._split_due():
            self.split()

    def _split_due(self) -> bool:
        f = self.files[-1]
        if self.max_file_bytes and self._fh.tell() >= self.max_file_bytes:
            return True
        return bool(self.max_file_ns and f['start_ns'] is not None
                    and f['end_ns'] - f['start_ns'] >= self.max_file_ns)

    def split(self) -> None:
        """End the open file (its summary written; synced and closed on a thread of its own,
        as a sync can take long) and go on in the next; ``metadata.yaml`` lists both."""
        self._write_chunk()
        self._finish_file()
        fh, syncer = self._fh, self._syncer
        self._syncer = None

        def close():
            if syncer is not None:
                syncer.close()
            try:
                os.fsync(fh.fileno())
            finally:
                fh.close()

        t = threading.Thread(target=close, name='bag_close', daemon=True)
        t.start()
        self._closers.append(t)
        self._open_file()
        self._write_metadata()

    def _write_chunk(self) -> bool:
        """Write the open chunk out, if it holds anything (whether it did)."""
        if not self._open_bytes:
            return False
        self._writer.flush()
        self._open_bytes = 0
        self._fh.flush()                # to the OS: a failing write is seen here, not later
        self._good = self._fh.tell()
        self._written = self._written_now()
        return True

    def _written_now(self) -> _Written:
        f = self.files[-1]
        return _Written({n: t['count'] for n, t in self.topics.items()}, f['count'],
                        f['end_ns'], self.end_ns)

    def _finish_file(self) -> None:
        """The open file's last records: the rosbag2 metadata record and the summary."""
        # what rosbag2's MCAP storage adds: the distribution, and (newer rosbag2) the metadata
        self._writer.add_metadata('rosbag2', {
            'ROS_DISTRO': 'jazzy',
            'serialized_metadata': yaml.safe_dump(self._metadata(final=True), sort_keys=False)})
        self._writer.finish()
        self._fh.flush()

    def flush(self) -> None:
        """Write the open chunk out and hand the file to the OS (a killed recorder loses
        nothing written so far); the sync to disk runs on a thread of its own, since it can
        take milliseconds and the caller may be a 1 kHz control loop (the recorder in a
        container)."""
        self.end_chunk()
        self._fh.flush()
        if self._syncer is None:
            self._syncer = FileSyncer(self._fh.fileno())
        self._syncer.wanted.set()

    @property
    def message_count(self) -> int:
        """Messages written so far, every topic."""
        return sum(t['count'] for t in self.topics.values())

    def close(self) -> None:
        """Finalize the bag: the last chunk, the last file's summary and the rosbag2 metadata
        (``metadata.yaml``); a second call does nothing."""
        if self.closed:
            return
        self._finish_file()             # the open chunk goes out with the summary
        self.closed = True
        if self._syncer is not None:
            self._syncer.close()
        os.fsync(self._fh.fileno())
        self._fh.close()
        for t in self._closers:
            t.join(timeout=30.0)
        self._write_metadata()

    def abandon(self, reason: str) -> list:
        """Stop writing after a write failed (the disk full, a file-size limit): the open
        file cut back to its last complete chunk, ended there with MCAP's data end and footer
        (no summary: readers read it to the end; if even those do not fit, the file is a
        prefix that a tolerant reader reads whole), closed; ``metadata.yaml`` written if it
        fits, marked not finalized with ``reason``. Raises nothing; returns what it could not
        do, in words."""
        if self.closed:
            return []
        self.closed, self.stopped = True, reason
        w, f = self._written, self.files[-1]
        f['count'], f['end_ns'], self.end_ns = w.file_count, w.file_end_ns, w.end_ns
        for n, t in self.topics.items():        # what the cut-off chunks held is not counted
            t['count'] = w.topic_counts.get(n, 0)
        if not self.files[-1]['count']:
            self.files[-1]['start_ns'] = None
        if not self.message_count:
            self.start_ns = self.end_ns = None
        left = []
        if self._syncer is not None:
            self._syncer.close()
        try:
            self._fh.close()            # what is left in its buffer may fail again
        except OSError:
            pass
        try:
            fd = os.open(self.path / self.files[-1]['path'], os.O_WRONLY)
            try:
                os.ftruncate(fd, self._good)
                os.lseek(fd, self._good, os.SEEK_SET)
                os.write(fd, _END_OF_DATA)
            finally:
                os.close(fd)
        except OSError as exc:
            left.append(f'the last file ends torn at byte {self._good} ({exc.strerror})')
        for t in self._closers:
            t.join(timeout=30.0)
        try:
            self._write_metadata()
        except OSError as exc:
            left.append(f'metadata.yaml not written ({exc.strerror})')
        return left

    def _write_metadata(self) -> None:
        info = self._metadata(final=self.closed and not self.stopped)
        tmp = self.path / 'metadata.yaml.tmp'
        tmp.write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False))
        tmp.replace(self.path / 'metadata.yaml')

    def _metadata(self, final: bool) -> dict:
        """The bag's rosbag2 metadata (version 9)."""
        start = self.start_ns or 0
        duration = (self.end_ns - self.start_ns) if self.start_ns is not None else 0
        info = {
            'version': 9, 'storage_identifier': 'mcap',
            'relative_file_paths': [f['path'] for f in self.files],
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': self.message_count,
            'topics_with_message_count': [
                {'topic_metadata': {'name': name, 'type': t['type'], 'serialization_format': 'cdr',
                                    'offered_qos_profiles': t['qos'],
                                    'type_description_hash': t['hash']},
                 'message_count': t['count']}
                for name, t in self.topics.items()],
            # chunk compression lives inside the MCAP file; rosbag2's file or message
            # compression (these two fields) is not used
            'compression_format': '', 'compression_mode': '',
            'files': [{'path': f['path'],
                       'starting_time': {'nanoseconds_since_epoch': f['start_ns'] or 0},
                       'duration': {'nanoseconds': (f['end_ns'] - f['start_ns'])
                                    if f['start_ns'] is not None else 0},
                       'message_count': f['count']} for f in self.files],
            'custom_data': {'trms_finalized': 'true' if final else 'false',
                            **({'trms_stopped': self.stopped} if self.stopped else {})},
            'ros_distro': 'jazzy',
        }
        return info


# libyaml's emitter when PyYAML has it: the same text, 0.1 ms a topic against 0.4
_YAML_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)


def _qos_yaml(profiles: list) -> str:
    """The offers as rosbag2 stores them: a YAML sequence in one string."""
    return yaml.dump(profiles, Dumper=_YAML_DUMPER, sort_keys=False).strip() if profiles else ''


def _mcap_version() -> str:
    from importlib.metadata import version
    return version('mcap')
