"""The pieces of an MCAP file that :class:`~trms_analysis.bagwriter.BagWriter` builds itself,
in the interfaces of the ``mcap`` library's writer (which it hands them to): the open chunk
with a fast path for messages (:class:`OpenChunk`), its per-channel message indexes written in
one piece (:class:`ChannelIndex`), and the file's chunk indexes spilled to disk until the
summary (:class:`SpilledIndexes`), so that a writer's memory stays bounded for any length of
run."""
from __future__ import annotations

import struct
import sys
import tempfile
from array import array
from pathlib import Path

from mcap.data_stream import RecordBuilder
from mcap.records import Opcode


class ChannelIndex:
    """One channel's message index of the open chunk, in the interface of the library's
    ``MessageIndex`` record (``write(stream)``), its (log time, offset) pairs in one array:
    written in one piece, where the library's record writes 16 bytes at a time (a 64 KiB chunk's
    indexes cost 0.25 ms that way, most of ending it).
    """

    HEADER = struct.Struct('<BQHI')         # opcode, record length, channel, pairs' length

    def __init__(self, channel_id: int):
        self.channel_id = channel_id
        self.pairs = array('Q')             # log time, offset, log time, offset, ...

    def write(self, stream) -> None:
        """The MCAP MessageIndex record of this channel's messages in the chunk."""
        pairs = self.pairs
        if sys.byteorder != 'little':       # MCAP is little-endian
            pairs = array('Q', pairs)
            pairs.byteswap()
        body = pairs.tobytes()
        stream.write(self.HEADER.pack(Opcode.MESSAGE_INDEX, 6 + len(body), self.channel_id,
                                      len(body)))
        stream.write(body)


class OpenChunk:
    """The open chunk, in the interface of the ``mcap`` library's chunk builder, with a
    fast path for messages: one ``struct`` pack per message record instead of a record object
    and six writes (a message of a 1 kHz topic cost the library's path about 10 us)."""

    MESSAGE = struct.Struct('<BQHIQQ')      # opcode, length, channel, sequence, two times
    OPCODE = 0x05

    def __init__(self):
        self.buf = bytearray()
        self.message_indices = {}
        self.num_messages = 0
        self.message_start_time = 0
        self.message_end_time = 0

    @property
    def count(self) -> int:
        """Bytes of records in the chunk so far."""
        return len(self.buf)

    def end(self) -> bytes:
        """The chunk's records, and an empty buffer for the next."""
        data, self.buf = bytes(self.buf), bytearray()
        return data

    def _record(self, record) -> None:
        rb = RecordBuilder()
        record.write(rb)
        self.buf += rb.end()

    add_channel = add_schema = _record

    def add_message(self, m) -> None:
        """Add an mcap ``Message`` record (as the mcap writer's chunk builder takes it)."""
        self.add(m.channel_id, m.sequence, m.log_time, m.publish_time, m.data)

    def add(self, channel: int, sequence: int, log_time: int, publish_time: int,
            data: bytes) -> None:
        """Add one message (times in ns) to the chunk and to its channel's index."""
        index = self.message_indices.get(channel)
        if index is None:
            index = self.message_indices[channel] = ChannelIndex(channel)
        buf = self.buf
        index.pairs.extend((log_time, len(buf)))
        buf += self.MESSAGE.pack(self.OPCODE, 22 + len(data), channel, sequence, log_time,
                                 publish_time)
        buf += data
        if self.num_messages == 0 or log_time < self.message_start_time:
            self.message_start_time = log_time
        if log_time > self.message_end_time:
            self.message_end_time = log_time
        self.num_messages += 1

    def reset(self) -> None:
        """Empty the chunk and its indexes."""
        self.buf = bytearray()
        self.message_indices.clear()
        self.num_messages = 0
        self.message_start_time = self.message_end_time = 0


class SpilledIndexes:
    """The chunk index records of one MCAP file, in the interface of the ``mcap`` writer's
    list of them (``append``, iteration at ``finish``): serialized to an unlinked temporary
    file as they come, read back once, as one raw record block, for the summary."""

    class _Raw:
        def __init__(self, data: bytes):
            self.data = data

        def write(self, builder: RecordBuilder) -> None:
            """The records as they are, into the summary being built."""
            builder.write(self.data)

    def __init__(self, folder: Path):
        self._file = tempfile.TemporaryFile(dir=folder, prefix='.chunk_index')
        self._count = 0

    def append(self, index) -> None:
        """One chunk index record, serialized, to the file."""
        rb = RecordBuilder()
        index.write(rb)
        self._file.write(rb.end())
        self._count += 1

    def __len__(self) -> int:
        return self._count

    def __iter__(self):
        self._file.seek(0)
        data = self._file.read()
        self._file.close()
        return iter([self._Raw(data)] if data else [])
