"""The reference firmware's portable C core (``firmware/core``), built for this machine as a
shared library and driven from Python (ctypes): the protocol's CRC, frame encoding and the
device's frame decoder, so that the tests hold the C code to the protocol page and to the
host's own decoder (:class:`trms_bridge.protocol.FrameDecoder`). No ROS.

:func:`build` runs ``make -C firmware host`` (a C99 compiler and make are needed; the library
goes to ``firmware/build/``) and returns the library's path; :func:`library` loads it once.
"""
from __future__ import annotations

import ctypes
import subprocess
from functools import lru_cache
from pathlib import Path

FIRMWARE = Path(__file__).resolve().parents[3] / 'firmware'
MAX_PAYLOAD, MAX_FRAME = 20, 29


class FirmwareError(RuntimeError):
    """The firmware could not be built here."""


def build(target: str = 'host', out: Path | None = None) -> Path:
    """``make -C firmware TARGET OUT=...``; the path of what it made."""
    out = Path(out) if out is not None else FIRMWARE / 'build'
    made = {'host': 'libtrms_fw.so', 'fuzz': 'fuzz_decoder'}[target]
    try:
        p = subprocess.run(['make', '-s', '-C', str(FIRMWARE), target, f'OUT={out}'],
                           capture_output=True, text=True, timeout=300)
    except FileNotFoundError:
        raise FirmwareError('make is not installed (the firmware needs make and a C99 '
                            'compiler: apt install build-essential)') from None
    if p.returncode != 0:
        raise FirmwareError(f'make {target} failed:\n{p.stdout}{p.stderr}')
    return out / made


class _Frame(ctypes.Structure):
    _fields_ = [('type', ctypes.c_uint8), ('seq', ctypes.c_uint16), ('length', ctypes.c_uint8),
                ('payload', ctypes.c_uint8 * MAX_PAYLOAD)]


class _Decoder(ctypes.Structure):
    _fields_ = [('buf', ctypes.c_uint8 * MAX_FRAME), ('n', ctypes.c_size_t),
                ('have_seq', ctypes.c_int), ('last_seq', ctypes.c_uint16),
                ('frames', ctypes.c_uint32), ('crc_errors', ctypes.c_uint32),
                ('bad_headers', ctypes.c_uint32), ('skipped_bytes', ctypes.c_uint32),
                ('seq_gaps', ctypes.c_uint32)]


class _Sensor(ctypes.Structure):
    _fields_ = [('device_time_us', ctypes.c_uint32), ('pitch_counts', ctypes.c_int32),
                ('yaw_counts', ctypes.c_int32), ('applied_main_mv', ctypes.c_int16),
                ('applied_tail_mv', ctypes.c_int16), ('status', ctypes.c_uint16),
                ('last_actuator_seq', ctypes.c_uint16)]


@lru_cache(maxsize=None)
def library() -> ctypes.CDLL:
    lib = ctypes.CDLL(str(build('host')))
    lib.trms_crc16.restype = ctypes.c_uint16
    lib.trms_crc16.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_uint16]
    lib.trms_encode.restype = ctypes.c_size_t
    lib.trms_encode.argtypes = [ctypes.c_uint8, ctypes.c_uint16, ctypes.c_char_p,
                                ctypes.c_uint8, ctypes.c_char_p]
    lib.trms_pack_sensor.argtypes = [ctypes.POINTER(_Sensor), ctypes.c_char_p]
    lib.trms_decoder_init.argtypes = [ctypes.POINTER(_Decoder)]
    for f in (lib.trms_decoder_push, lib.trms_decoder_poll):
        f.restype = ctypes.c_int
    lib.trms_decoder_push.argtypes = [ctypes.POINTER(_Decoder), ctypes.c_uint8,
                                      ctypes.POINTER(_Frame)]
    lib.trms_decoder_poll.argtypes = [ctypes.POINTER(_Decoder), ctypes.POINTER(_Frame)]
    return lib


def crc16(data: bytes) -> int:
    return library().trms_crc16(data, len(data), 0xFFFF)


def encode(type_code: int, seq: int, payload: bytes) -> bytes:
    """A frame as the C encoder writes it (b'' if the type or length is wrong)."""
    out = ctypes.create_string_buffer(MAX_FRAME)
    n = library().trms_encode(type_code, seq & 0xFFFF, payload, len(payload), out)
    return out.raw[:n]


def pack_sensor(s) -> bytes:
    """The payload of a :class:`trms_bridge.protocol.Sensor`, packed by the C core."""
    c = _Sensor(*(getattr(s, f) for f in s.__dataclass_fields__))
    out = ctypes.create_string_buffer(20)
    library().trms_pack_sensor(ctypes.byref(c), out)
    return out.raw


class Decoder:
    """The C decoder, fed bytes: the frames it gives back, as (type, seq, payload), and its
    counters under the host decoder's names."""

    def __init__(self):
        self._d = _Decoder()
        library().trms_decoder_init(ctypes.byref(self._d))

    def feed(self, data: bytes) -> list:
        lib, d, f, out = library(), ctypes.byref(self._d), _Frame(), []
        fp = ctypes.byref(f)
        for b in data:
            r = lib.trms_decoder_push(d, b, fp)
            while r:
                out.append((f.type, f.seq, bytes(f.payload[:f.length])))
                r = lib.trms_decoder_poll(d, fp)
        return out

    def counters(self) -> dict:
        d = self._d
        return {'frames': d.frames, 'crc_errors': d.crc_errors, 'bad_headers': d.bad_headers,
                'skipped_bytes': d.skipped_bytes, 'seq_gaps': d.seq_gaps}
