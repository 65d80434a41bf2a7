"""The reference firmware's portable C core (``firmware/core``), built for this machine as a
shared library and driven from Python (ctypes): the protocol's CRC, frame encoding and the
device's frame decoder, so that the tests hold the C code to the protocol page and to the
host's own decoder (:class:`trms_bridge.protocol.FrameDecoder`); and the device's logic
(:class:`FirmwareDevice`: watchdog, latches, clamp, the frames it sends), which the device
emulator runs instead of its own with ``--device firmware``: the host port. No ROS.

Why this binding: the C core is what a board runs, byte for byte; what a board has besides
(its timer, the encoders, the drivers) is here the emulator's pty, real-time loop and plant
model, which exist and are tested, so the core goes behind them as a library rather than
into a second emulator that would repeat them in C.

:func:`build` runs ``make -C firmware host`` (a C99 compiler and make are needed; the library
goes to ``firmware/build/``) and returns the library's path; :func:`library` loads it once.
:class:`Board` drives the sample loop every board runs (``trms_board``) with its hardware in
Python. For the boards' own builds: :func:`run_avr_bench` (the AVR image's cycle counts in
simavr), :func:`run_m4_bench` (the core's instruction counts on a Cortex-M4 in QEMU) and
:func:`run_sim_mega` (the AVR image with its peripherals in simavr).
"""
from __future__ import annotations

import ctypes
import json
import re
import shutil
import subprocess
from functools import lru_cache
from pathlib import Path

FIRMWARE = Path(__file__).resolve().parents[3] / 'firmware'
# The core's own limits (firmware/core/trms_protocol.h: TRMS_MAX_PAYLOAD, TRMS_MAX_FRAME), which
# the ctypes structures below mirror; the host's decoder accepts up to protocol.MAX_PAYLOAD.
CORE_MAX_PAYLOAD, CORE_MAX_FRAME = 20, 29


class FirmwareError(RuntimeError):
    """The firmware could not be built here."""


def build(target: str = 'host', out: Path | None = None) -> Path:
    """``make -C firmware TARGET OUT=...``; the path of what it made."""
    out = Path(out) if out is not None else FIRMWARE / 'build'
    made = {'host': 'libtrms_fw.so', 'fuzz': 'fuzz_decoder', 'avr': 'trms_avr.hex',
            'arm': 'trms_stm32f411.bin', 'avr-bench': 'bench_avr.elf',
            'arm-bench': 'bench_m4.elf', 'sim-mega': 'sim_mega',
            'sizes': 'sizes.json'}[target]
    try:
        p = subprocess.run(['make', '-s', '-C', str(FIRMWARE), target, f'OUT={out}'],
                           capture_output=True, text=True, timeout=300)
    except FileNotFoundError:
        raise FirmwareError('make is not installed (the firmware needs make and a C99 '
                            'compiler: apt install build-essential)') from None
    if p.returncode != 0:
        raise FirmwareError(f'make {target} failed:\n{p.stdout}{p.stderr}')
    return out / made


def _json_object(text: str, what: str) -> dict:
    """The first JSON object in a simulator's output."""
    try:
        return json.JSONDecoder().raw_decode(text, text.index('{'))[0]
    except ValueError:
        raise FirmwareError(f'{what} gave no result line:\n{text[-2000:]}') from None


def run_avr_bench(elf: Path, timeout: float = 60.0) -> dict:
    """Run the AVR image's cycle-count build (``make avr-bench``) in simavr at 16 MHz; its
    JSON line (cycle counts, stack depth, and what the core computed on the 8-bit part)."""
    if shutil.which('simavr') is None:
        raise FirmwareError('simavr is not installed (apt install simavr)')
    p = subprocess.run(['simavr', '-m', 'atmega2560', '-f', '16000000', str(elf)],
                       capture_output=True, text=True, timeout=timeout)
    # simavr colours what the UART prints and breaks its lines
    text = re.sub(r'\x1b\[[0-9;]*m', '', p.stdout + p.stderr)
    return _json_object(re.sub(r'\.?\n', '', text), 'simavr')


def run_sim_mega(out: Path, timeout: float = 120.0) -> dict:
    """The ATmega2560 image in simavr with its peripherals (``make avr sim-mega``; the script
    is in ``firmware/host/sim_mega.c``): ``pwm``, the compare registers after each change, as
    {device us: (main, tail)}; ``uart``, every byte the device sent; ``end_us``."""
    build('avr', out)
    p = subprocess.run([str(build('sim-mega', out)), str(Path(out) / 'trms_avr.elf')],
                       capture_output=True, text=True, timeout=timeout)
    if p.returncode != 0:
        raise FirmwareError(f'sim_mega failed:\n{p.stdout}{p.stderr}')
    r = _json_object(p.stdout, 'sim_mega')      # after simavr's own loader lines
    pwm = {}
    for t, main, tail in r['pwm']:      # the last value at each instant: a 16-bit register
        pwm[t] = (main, tail)           # is written a byte at a time
    return {'pwm': pwm, 'uart': bytes.fromhex(r['uart']), 'end_us': r['end_us']}


def run_m4_bench(elf: Path, timeout: float = 60.0) -> dict:
    """Run the Cortex-M4 instruction-count build (``make arm-bench``) in QEMU (the MPS2 AN386
    board, one nanosecond of virtual time per instruction); its JSON line."""
    if shutil.which('qemu-system-arm') is None:
        raise FirmwareError('qemu-system-arm is not installed (apt install qemu-system-arm)')
    p = subprocess.run(['qemu-system-arm', '-M', 'mps2-an386', '-nographic', '-icount',
                        'shift=0', '-semihosting-config', 'enable=on,target=native',
                        '-kernel', str(elf)], capture_output=True, text=True,
                       timeout=timeout, stdin=subprocess.DEVNULL)
    return _json_object(p.stdout + p.stderr, 'qemu')     # semihosting writes to its stderr


class _Frame(ctypes.Structure):
    _fields_ = [('type', ctypes.c_uint8), ('seq', ctypes.c_uint16), ('length', ctypes.c_uint8),
                ('payload', ctypes.c_uint8 * CORE_MAX_PAYLOAD)]


class _Decoder(ctypes.Structure):
    _fields_ = [('buf', ctypes.c_uint8 * CORE_MAX_FRAME), ('n', ctypes.c_size_t),
                ('have_seq', ctypes.c_int), ('last_seq', ctypes.c_uint16),
                ('frames', ctypes.c_uint32), ('crc_errors', ctypes.c_uint32),
                ('bad_headers', ctypes.c_uint32), ('skipped_bytes', ctypes.c_uint32),
                ('seq_gaps', ctypes.c_uint32)]


class _Sensor(ctypes.Structure):
    _fields_ = [('device_time_us', ctypes.c_uint32), ('pitch_counts', ctypes.c_int32),
                ('yaw_counts', ctypes.c_int32), ('applied_main_mv', ctypes.c_int16),
                ('applied_tail_mv', ctypes.c_int16), ('status', ctypes.c_uint16),
                ('last_actuator_seq', ctypes.c_uint16)]


class _DeviceConfig(ctypes.Structure):
    _fields_ = [('rate_hz', ctypes.c_uint16), ('watchdog_ms', ctypes.c_uint16),
                ('pitch_counts_per_turn', ctypes.c_uint16),
                ('yaw_counts_per_turn', ctypes.c_uint16), ('limit_mv', ctypes.c_int16),
                ('firmware_major', ctypes.c_uint8), ('firmware_minor', ctypes.c_uint8)]


class _Device(ctypes.Structure):
    _fields_ = [('cfg', _DeviceConfig), ('rx', _Decoder), ('seq', ctypes.c_uint16),
                ('main_mv', ctypes.c_int16), ('tail_mv', ctypes.c_int16),
                ('applied_main_mv', ctypes.c_int16), ('applied_tail_mv', ctypes.c_int16),
                ('have_actuator', ctypes.c_int), ('last_actuator_us', ctypes.c_uint32),
                ('last_actuator_seq', ctypes.c_uint16), ('latched', ctypes.c_uint16),
                ('rx_error', ctypes.c_int), ('rx_errors_seen', ctypes.c_uint32),
                ('actuator_frames', ctypes.c_uint32), ('out', ctypes.c_uint8 * 128),
                ('out_n', ctypes.c_size_t)]


class Pwm(ctypes.Structure):
    """``trms_pwm``: an output's compare value for a voltage (``trms_board.h``)."""
    _fields_ = [('top', ctypes.c_uint16), ('full_scale_mv', ctypes.c_int16),
                ('scale_q16', ctypes.c_uint32)]

    def __init__(self, top: int, full_scale_mv: int):
        super().__init__()
        library().trms_pwm_init(ctypes.byref(self), top, full_scale_mv)

    def compare(self, mv: int) -> int:
        """The timer's compare value for ``mv`` millivolts (the firmware's conversion)."""
        return library().trms_pwm_compare(ctypes.byref(self), mv)

    def mv(self, compare: int) -> int:
        """The millivolts a compare value stands for (the inverse)."""
        return library().trms_pwm_mv(ctypes.byref(self), compare)


def quadrature(previous_ab: int, ab: int) -> int:
    """``trms_quadrature``: -1, 0, +1, or :data:`QUAD_SKIP` for a missed edge."""
    return library().trms_quadrature_step(previous_ab, ab)


QUAD_SKIP = 2

# trms_board's hardware functions
READ_ENCODERS = ctypes.CFUNCTYPE(None, ctypes.POINTER(ctypes.c_int32),
                                 ctypes.POINTER(ctypes.c_int32))
READ_INPUTS = ctypes.CFUNCTYPE(ctypes.c_uint16)
RECEIVE = ctypes.CFUNCTYPE(ctypes.c_size_t, ctypes.POINTER(ctypes.c_uint8), ctypes.c_size_t)
SEND = ctypes.CFUNCTYPE(ctypes.c_size_t, ctypes.POINTER(ctypes.c_uint8), ctypes.c_size_t)
DRIVE = ctypes.CFUNCTYPE(None, ctypes.c_uint16, ctypes.c_uint16)


class _Board(ctypes.Structure):
    _fields_ = [('read_encoders', READ_ENCODERS), ('read_inputs', READ_INPUTS),
                ('receive', RECEIVE), ('send', SEND), ('drive', DRIVE), ('pwm', Pwm),
                ('actuator_frames_seen', ctypes.c_uint32), ('encoder_fault', ctypes.c_uint16)]


class Board:
    """A board for ``trms_board_sample`` and ``trms_board_poll`` (the sample loop every port
    runs), its hardware in Python: set :attr:`counts` and :attr:`inputs`, queue host bytes
    with :meth:`host_sends`; what the device sent is in :attr:`sent`, the outputs' compare
    values in :attr:`compares`."""

    def __init__(self, top: int = 400, full_scale_mv: int = 2500, rate_hz: int = 1000,
                 watchdog_ms: int = 50, limit_mv: int = 2500, counts_per_turn: int = 4096):
        self.counts, self.inputs = (0, 0), 0
        self.rx, self.sent, self.compares = bytearray(), bytearray(), []
        self._cfg = _DeviceConfig(rate_hz, watchdog_ms, counts_per_turn, counts_per_turn,
                                  limit_mv, 1, 0)
        self.device = _Device()
        self._fns = (READ_ENCODERS(self._read_encoders), READ_INPUTS(lambda: self.inputs),
                     RECEIVE(self._receive), SEND(self._send), DRIVE(self._drive))
        self._b = _Board(*self._fns, Pwm(top, full_scale_mv), 0, 0)
        library().trms_device_init(ctypes.byref(self.device), ctypes.byref(self._cfg))

    def _read_encoders(self, pitch, yaw):
        pitch[0], yaw[0] = self.counts

    def _receive(self, buf, max_n):
        n = min(max_n, len(self.rx))
        for i in range(n):
            buf[i] = self.rx[i]
        del self.rx[:n]
        return n

    def _send(self, buf, n):
        self.sent += bytes(buf[:n])
        return n

    def _drive(self, main, tail):
        self.compares.append((main, tail))

    def host_sends(self, data: bytes) -> None:
        """Bytes from the host into the board's receive buffer."""
        self.rx += data

    def sample(self, now_us: int) -> None:
        """The board's sample interrupt at ``now_us`` (the firmware's sample loop)."""
        library().trms_board_sample(ctypes.byref(self.device), ctypes.byref(self._b),
                                    now_us & 0xFFFFFFFF)

    def poll(self, now_us: int) -> None:
        """The board's main-loop poll at ``now_us`` (received bytes, the watchdog)."""
        library().trms_board_poll(ctypes.byref(self.device), ctypes.byref(self._b),
                                  now_us & 0xFFFFFFFF)


@lru_cache(maxsize=None)
def library() -> ctypes.CDLL:
    """The firmware's host port as a shared library (built on first use), its functions'
    argument types declared."""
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
    for name, struct in (('trms_device_sizeof', _Device), ('trms_decoder_sizeof', _Decoder),
                         ('trms_board_sizeof', _Board)):
        getattr(lib, name).restype = ctypes.c_size_t
        if getattr(lib, name)() != ctypes.sizeof(struct):
            raise FirmwareError(f'{name[:-7]}: the C structure and its binding differ in size; '
                                'update trms_bridge.firmware')
    dev = ctypes.POINTER(_Device)
    lib.trms_device_init.argtypes = [dev, ctypes.POINTER(_DeviceConfig)]
    lib.trms_device_receive.argtypes = [dev, ctypes.c_char_p, ctypes.c_size_t, ctypes.c_uint32]
    lib.trms_device_watchdog.argtypes = [dev, ctypes.c_uint32]
    lib.trms_device_watchdog.restype = ctypes.c_int
    lib.trms_device_measure.argtypes = [dev, ctypes.c_uint32, ctypes.c_int32, ctypes.c_int32,
                                        ctypes.c_uint16]
    lib.trms_device_measure.restype = ctypes.c_size_t
    lib.trms_device_outputs.argtypes = [dev, ctypes.c_uint32, ctypes.c_uint16,
                                        ctypes.POINTER(ctypes.c_int16),
                                        ctypes.POINTER(ctypes.c_int16)]
    lib.trms_device_sent.argtypes = [dev]
    pwm = ctypes.POINTER(Pwm)
    lib.trms_pwm_init.argtypes = [pwm, ctypes.c_uint16, ctypes.c_int16]
    lib.trms_pwm_compare.argtypes = [pwm, ctypes.c_int16]
    lib.trms_pwm_compare.restype = ctypes.c_uint16
    lib.trms_pwm_mv.argtypes = [pwm, ctypes.c_uint16]
    lib.trms_pwm_mv.restype = ctypes.c_int16
    lib.trms_quadrature_step.argtypes = [ctypes.c_uint8, ctypes.c_uint8]
    lib.trms_quadrature_step.restype = ctypes.c_int
    for f in (lib.trms_board_sample, lib.trms_board_poll):
        f.argtypes = [dev, ctypes.POINTER(_Board), ctypes.c_uint32]
    return lib


def crc16(data: bytes) -> int:
    """The protocol's CRC-16 of ``data``, computed by the firmware."""
    return library().trms_crc16(data, len(data), 0xFFFF)


def encode(type_code: int, seq: int, payload: bytes) -> bytes:
    """A frame as the C encoder writes it (b'' if the type or length is wrong)."""
    out = ctypes.create_string_buffer(CORE_MAX_FRAME)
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
        """Bytes into the firmware's decoder: the complete frames as (type, seq, payload)."""
        lib, d, f, out = library(), ctypes.byref(self._d), _Frame(), []
        fp = ctypes.byref(f)
        for b in data:
            r = lib.trms_decoder_push(d, b, fp)
            while r:
                out.append((f.type, f.seq, bytes(f.payload[:f.length])))
                r = lib.trms_decoder_poll(d, fp)
        return out

    def counters(self) -> dict:
        """The firmware decoder's counters: frames, CRC errors, bad headers, bytes skipped,
        sequence gaps."""
        d = self._d
        return {'frames': d.frames, 'crc_errors': d.crc_errors, 'bad_headers': d.bad_headers,
                'skipped_bytes': d.skipped_bytes, 'seq_gaps': d.seq_gaps}


class _Counters:
    """The device's receiver counters, as the emulator's decoder reports them."""

    def __init__(self, device):
        self._device = device

    def counters(self) -> dict:
        """The device's receive counters, as the Python decoder's."""
        d = self._device._d.rx
        return {'frames': d.frames, 'crc_errors': d.crc_errors, 'bad_headers': d.bad_headers,
                'skipped_bytes': d.skipped_bytes, 'seq_gaps': d.seq_gaps}


class FirmwareDevice:
    """The device emulator's device (:class:`trms_bridge.emulator.DeviceEmulator`'s
    interface: reset, measure, receive, advance) with the C core deciding everything a board
    decides: the frames, the watchdog, the latches, the clamp. The plant, its encoders (the
    calibration) and time stay here, as a board's hardware would stay outside its core."""

    def __init__(self, plant, calibration, rate_hz: int = 1000, watchdog_ms: int = 50,
                 u_limit: float = 2.5, firmware=(1, 0)):
        self.plant, self.calibration = plant, calibration
        self.rate_hz = int(rate_hz)
        self.period_us = int(round(1e6 / rate_hz))
        self.u_limit = u_limit
        self._cfg = _DeviceConfig(self.rate_hz, int(watchdog_ms),
                                  calibration.pitch.counts_per_turn,
                                  calibration.yaw.counts_per_turn,
                                  int(round(u_limit * 1000)), firmware[0], firmware[1])
        self._lib = library()
        self._d = _Device()
        self.decoder = _Counters(self)
        self.reset()

    def reset(self) -> None:
        """Power-up."""
        self.plant.reset()
        self.power_cycle()

    def power_cycle(self) -> None:
        """The device restarts (the plant, the beam, goes on): the core initialised again,
        its clock from 0."""
        self._lib.trms_device_init(ctypes.byref(self._d), ctypes.byref(self._cfg))
        self.k = 0

    @property
    def time_us(self) -> int:
        """The device's clock (us): samples times the period."""
        return self.k * self.period_us

    @property
    def actuator_frames(self) -> int:
        """ACTUATOR frames the device has applied."""
        return self._d.actuator_frames

    def _take(self) -> bytes:
        out = bytes(self._d.out[:self._d.out_n])
        self._lib.trms_device_sent(ctypes.byref(self._d))
        return out

    def measure(self) -> bytes:
        """The plant's angles as encoder counts through the firmware: the SENSOR frame bytes to
        send."""
        psi, phi = self.plant.measure()
        self._lib.trms_device_measure(ctypes.byref(self._d), self.time_us & 0xFFFFFFFF,
                                      self.calibration.pitch.counts(psi),
                                      self.calibration.yaw.counts(phi), 0)
        return self._take()

    def receive(self, data: bytes) -> None:
        """Bytes from the host, handled by the firmware at the device's time."""
        self._lib.trms_device_receive(ctypes.byref(self._d), data, len(data),
                                      self.time_us & 0xFFFFFFFF)

    def advance(self) -> None:
        """One period: the firmware's outputs (its watchdog included) drive the plant."""
        m, t = ctypes.c_int16(), ctypes.c_int16()
        self._lib.trms_device_outputs(ctypes.byref(self._d), self.time_us & 0xFFFFFFFF, 0,
                                      ctypes.byref(m), ctypes.byref(t))
        self.plant.step(self.time_us * 1e-6, self.period_us * 1e-6, m.value * 1e-3,
                        t.value * 1e-3)
        self.k += 1
