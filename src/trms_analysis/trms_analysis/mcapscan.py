"""A fast, crash-tolerant scan of an MCAP file's records (MCAP format version 0).

The ``mcap`` library's stream reader builds a Python object per record; at 1 kHz and seven
topics, a minute of recording is 420 000 of them, and that alone took seconds. This scan reads the
file through ``mmap`` and unpacks only what a bag reader needs: schemas (id -> name),
channels (id -> topic, schema) and messages (channel, log time, publish time, payload), inside
chunks or not.

It stops at the first record that is cut short or fails its CRC and says so, so a file whose
writer was killed yields every complete chunk before the tear. Chunks compressed with zstd or
lz4 (as ``ros2 bag record`` may write them) are decompressed; uncompressed ones are read in
place.
"""
from __future__ import annotations

import mmap
import struct
import zlib
from dataclasses import dataclass, field
from typing import Callable

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_DATA_END = 0x0F

_REC = struct.Struct('<BQ')                  # opcode, content length
_MSG = struct.Struct('<BQHIQQ')              # ... + channel, sequence, log time, publish time
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')
_CHUNK = struct.Struct('<QQQI')              # start, end, uncompressed size, uncompressed crc


class ScanError(ValueError):
    """The file is not an MCAP file at all."""


@dataclass
class Scan:
    """What a scan of an MCAP file found: schemas, channels, each channel's messages, and
    whether it ended cleanly."""

    schemas: dict = field(default_factory=dict)     # schema id -> type name
    channels: dict = field(default_factory=dict)    # channel id -> (topic, schema id)
    messages: dict = field(default_factory=dict)    # channel id -> list of (log_ns, bytes)
    publish: dict = field(default_factory=dict)     # channel id -> list of publish_ns, alike
    finalized: bool = False                         # the footer was reached
    torn: str = ''                                  # why the scan stopped early, if it did
    encodings: dict = field(default_factory=dict)   # channel id -> message encoding (cdr)
    compression: set = field(default_factory=set)   # the chunks' compressions ('' for none)
    topics: frozenset | None = None                 # the topics whose messages are kept
    kept: set = field(default_factory=set)          # their channel ids, as they come


def _string(buf, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    end = pos + 4 + n
    if end > len(buf):
        raise IndexError('string past the end of its record')
    return bytes(buf[pos + 4:end]).decode(), end


def _decompress(kind: str, data, size: int) -> bytes:
    if kind == 'zstd':
        import zstandard
        return zstandard.ZstdDecompressor().decompress(bytes(data), max_output_size=size)
    if kind == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(bytes(data))
    raise ValueError(f'chunk compression {kind!r} is not supported')


def _records(scan: Scan, buf, pos: int, end: int, top: bool) -> int:
    """Read the records in buf[pos:end]; return the position after the last complete one."""
    messages, publish = scan.messages, scan.publish
    unpack_msg, unpack_rec = _MSG.unpack_from, _REC.unpack_from
    while pos + 9 <= end:
        op, length = unpack_rec(buf, pos)
        body, nxt = pos + 9, pos + 9 + length
        if nxt > end:
            raise EOFError(f'record (opcode {op}) cut short at byte {pos}')
        if op == OP_MESSAGE:
            _, _, channel, _, log_time, publish_time = unpack_msg(buf, pos)
            if scan.topics is not None and channel not in scan.kept:
                pos = nxt
                continue
            lst = messages.get(channel)
            if lst is None:
                lst = messages[channel] = []
                publish[channel] = []
            lst.append((log_time, bytes(buf[body + 22:nxt])))
            publish[channel].append(publish_time)
        elif op == OP_CHUNK:
            _, _, size, crc = _CHUNK.unpack_from(buf, body)
            kind, p = _string(buf, body + 28)
            (n,) = _U64.unpack_from(buf, p)
            data = buf[p + 8:p + 8 + n]
            if p + 8 + n > nxt:
                raise EOFError(f'chunk at byte {pos} cut short')
            scan.compression.add(kind)
            raw = data if kind == '' else _decompress(kind, data, size)
            if crc and zlib.crc32(raw) != crc:
                raise ValueError(f'chunk at byte {pos} fails its CRC')
            _records(scan, memoryview(raw), 0, len(raw), False)
        elif op == OP_SCHEMA:
            (sid,) = _U16.unpack_from(buf, body)
            name, _ = _string(buf, body + 2)
            if sid:
                scan.schemas[sid] = name
        elif op == OP_CHANNEL:
            cid, sid = struct.unpack_from('<HH', buf, body)
            topic, p = _string(buf, body + 4)
            scan.channels[cid] = (topic, sid)
            scan.encodings[cid], _ = _string(buf, p)
            if scan.topics is not None and topic in scan.topics:
                scan.kept.add(cid)
            messages.setdefault(cid, [])
            publish.setdefault(cid, [])
        elif op == OP_FOOTER and top:
            scan.finalized = True
            return nxt
        pos = nxt
    if pos != end and not top:
        raise EOFError('chunk ends inside a record')
    return pos


def scan_mcap(path, progress: Callable[[int, int], None] | None = None,
              topics=None) -> Scan:
    """Scan the MCAP file at ``path``. ``progress(done_bytes, total_bytes)`` is called as the
    scan moves through the file (about every 8 MiB). ``topics``: keep only these topics'
    messages (every channel is still listed)."""
    scan = Scan(topics=None if topics is None else frozenset(topics))
    with open(path, 'rb') as fh:
        head = fh.read(8)
        if head != MAGIC:
            raise ScanError('no MCAP magic at the start')
        size = fh.seek(0, 2)
        if size <= 8:
            raise ScanError('nothing after the MCAP magic')
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            buf = memoryview(mm)
            try:
                pos, step, mark = 8, 8 << 20, 0
                while pos < size and not scan.finalized:
                    # One top-level record at a time, so progress and tears are per record.
                    if pos + 9 > size:
                        raise EOFError(f'record header cut short at byte {pos}')
                    _, length = _REC.unpack_from(buf, pos)
                    pos = _records(scan, buf, pos, min(size, pos + 9 + length), True)
                    if progress is not None and pos - mark >= step:
                        progress(pos, size)
                        mark = pos
            except (EOFError, ValueError, IndexError, struct.error, UnicodeDecodeError) as exc:
                scan.torn = f'{type(exc).__name__}: {exc}'
            finally:
                buf.release()
    if progress is not None:
        progress(size, size)
    return scan
