"""The bridge's serial protocol, version 1 (specification: ``docs/bridge-protocol.md``). No ROS.

Frame (all integers little-endian)::

    0xA5 0x5A | version u8 | type u8 | seq u16 | length u8 | payload (length bytes) | crc u16

The CRC is CRC-16/CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF, no reflection, no final
XOR) over version .. payload. :class:`FrameDecoder` takes bytes as they come, returns the valid
frames, and counts and drops everything else, resynchronising on the next ``0xA5 0x5A``.
"""
from __future__ import annotations

import binascii
import math
import struct
from dataclasses import dataclass

SYNC = b'\xa5\x5a'
VERSION = 1
HEADER = struct.Struct('<2sBBHB')           # sync, version, type, seq, length
HEADER_SIZE = HEADER.size                   # 7
CRC_SIZE = 2
MAX_PAYLOAD = 64

# Frame types
SENSOR, ACTUATOR, HEARTBEAT, HELLO, HELLO_REQUEST = 0x10, 0x20, 0x30, 0x40, 0x41

# SENSOR status flags (device -> host)
ST_WATCHDOG = 1 << 0        # device watchdog tripped: no valid ACTUATOR frame in watchdog_ms
ST_ESTOP = 1 << 1           # the rig's own e-stop button is pressed
ST_LIMIT = 1 << 2           # an end switch is hit
ST_DRIVER_FAULT = 1 << 3    # a motor driver reports a fault
ST_ENCODER_FAULT = 1 << 4   # an encoder reading is invalid
ST_BOOT = 1 << 5            # first second after power-up (counts are relative to power-up)
ST_RX_ERROR = 1 << 6        # the device dropped a corrupt frame since its last SENSOR frame
STATUS_NAMES = {ST_WATCHDOG: 'device_watchdog', ST_ESTOP: 'device_estop', ST_LIMIT: 'limit',
                ST_DRIVER_FAULT: 'driver_fault', ST_ENCODER_FAULT: 'encoder_fault',
                ST_BOOT: 'boot', ST_RX_ERROR: 'device_rx_error'}
# Flags that mean the device's outputs are off
ST_OUTPUTS_OFF = ST_WATCHDOG | ST_ESTOP | ST_LIMIT | ST_DRIVER_FAULT

# ACTUATOR flags (host -> device)
ACT_ENABLE = 1 << 0         # drive the motors; without it the device applies 0 V
ACT_CLEAR = 1 << 1          # clear the device's latched faults (if their cause is gone)

MV_LIMIT = 32767            # int16 millivolts


@dataclass(frozen=True)
class Sensor:
    """SENSOR frame (device to host, every sample): the device's clock, both encoders' counts,
    the voltages applied up to this sample (mV), status flags, the last actuator frame applied."""
    device_time_us: int     # u32, wraps
    pitch_counts: int       # i32
    yaw_counts: int         # i32
    applied_main_mv: int    # i16: what the drivers were driven with up to this sample
    applied_tail_mv: int    # i16
    status: int             # u16 flags ST_*
    last_actuator_seq: int  # u16: seq of the last ACTUATOR frame applied
    FORMAT = struct.Struct('<IiihhHH')


@dataclass(frozen=True)
class Actuator:
    """ACTUATOR frame (host to device): both voltages (mV) and flags."""
    main_mv: int            # i16
    tail_mv: int            # i16
    flags: int              # u8 ACT_*
    FORMAT = struct.Struct('<hhB')


@dataclass(frozen=True)
class Heartbeat:
    """HEARTBEAT frame (either way): the sender's clock (ms), to keep an idle link alive."""
    time_ms: int            # u32, sender's clock
    FORMAT = struct.Struct('<I')


@dataclass(frozen=True)
class Hello:
    """HELLO frame (device to host, on connection): protocol and firmware versions, sample rate,
    the device's watchdog, both encoders' counts per turn."""
    protocol: int           # u8
    firmware_major: int     # u8
    firmware_minor: int     # u8
    flags: int              # u8, reserved (0)
    rate_hz: int            # u16: SENSOR frames per second
    watchdog_ms: int        # u16: device-side watchdog
    pitch_counts_per_turn: int  # u16
    yaw_counts_per_turn: int    # u16
    FORMAT = struct.Struct('<BBBBHHHH')


@dataclass(frozen=True)
class HelloRequest:
    """HELLO_REQUEST frame (host to device): ask for a HELLO."""
    FORMAT = struct.Struct('<')


TYPES = {SENSOR: Sensor, ACTUATOR: Actuator, HEARTBEAT: Heartbeat, HELLO: Hello,
         HELLO_REQUEST: HelloRequest}
CODES = {cls: code for code, cls in TYPES.items()}


@dataclass(frozen=True)
class Frame:
    """A decoded frame: its sequence number and its body (one of the frame types)."""
    seq: int
    body: object


def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE (polynomial 0x1021, initial 0xFFFF, no reflection, no final XOR);
    ``crc16(b'123456789') == 0x29B1``. ``binascii.crc_hqx`` is that CRC from a given initial
    value, in C: a twentieth of a table-driven loop in Python."""
    return binascii.crc_hqx(data, crc)


def encode(body, seq: int) -> bytes:
    """One frame carrying ``body`` (a Sensor, Actuator, ... instance) with sequence ``seq``."""
    fmt = body.FORMAT
    payload = fmt.pack(*(getattr(body, f) for f in body.__dataclass_fields__))
    head = HEADER.pack(SYNC, VERSION, CODES[type(body)], seq & 0xFFFF, len(payload))
    crc = crc16(head[2:] + payload)
    return head + payload + struct.pack('<H', crc)


def volts_to_mv(u: float, u_max: float) -> int:
    """A voltage for the wire: NaN/Inf -> 0, clamped to +-u_max, in integer millivolts."""
    if not math.isfinite(u):
        return 0
    u = min(max(u, -u_max), u_max)
    mv = int(round(u * 1000.0))
    limit = min(int(u_max * 1000.0), MV_LIMIT)
    return min(max(mv, -limit), limit)


class FrameDecoder:
    """Bytes in, valid frames out; corrupt, truncated and unknown frames counted and dropped.

    Counters: ``frames`` (valid), ``crc_errors``, ``bad_headers`` (wrong version, unknown
    type, impossible length), ``skipped_bytes`` (bytes thrown away while resynchronising),
    ``seq_gaps`` (frames missing between two valid ones, by the sender's sequence number, which
    counts every frame it sends, of any type).
    """

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        """Drop what is buffered (a new connection); the counters stay."""
        self.buf = bytearray()
        self.frames = 0
        self.crc_errors = 0
        self.bad_headers = 0
        self.skipped_bytes = 0
        self.seq_gaps = 0
        self._last_seq = None

    def _skip(self, n: int) -> None:
        del self.buf[:n]
        self.skipped_bytes += n

    def feed(self, data: bytes) -> list:
        """Append ``data``; return the frames completed by it, in order."""
        buf = self.buf
        buf += data
        out = []
        while True:
            i = buf.find(SYNC)
            if i < 0:
                # Keep a trailing 0xA5: it may be the first half of the next sync.
                keep = 1 if buf[-1:] == SYNC[:1] else 0
                self._skip(len(buf) - keep)
                return out
            if i:
                self._skip(i)
            if len(buf) < HEADER_SIZE:
                return out
            _, version, code, seq, length = HEADER.unpack_from(buf, 0)
            cls = TYPES.get(code)
            if version != VERSION or cls is None or length != cls.FORMAT.size:
                self.bad_headers += 1
                self._skip(1)
                continue
            end = HEADER_SIZE + length + CRC_SIZE
            if len(buf) < end:
                return out
            (crc,) = struct.unpack_from('<H', buf, end - CRC_SIZE)
            if crc16(bytes(buf[2:end - CRC_SIZE])) != crc:
                self.crc_errors += 1
                self._skip(1)
                continue
            body = cls(*cls.FORMAT.unpack_from(buf, HEADER_SIZE))
            last = self._last_seq
            if last is not None:
                gap = (seq - last - 1) & 0xFFFF
                self.seq_gaps += gap if gap < 0x8000 else 0     # else: a repeat, not a loss
            self._last_seq = seq
            del buf[:end]
            self.frames += 1
            out.append(Frame(seq, body))

    def counters(self) -> dict:
        """What the decoder has seen so far: frames, CRC errors, bad headers, bytes skipped,
        sequence gaps."""
        return {'frames': self.frames, 'crc_errors': self.crc_errors,
                'bad_headers': self.bad_headers, 'skipped_bytes': self.skipped_bytes,
                'seq_gaps': self.seq_gaps}
