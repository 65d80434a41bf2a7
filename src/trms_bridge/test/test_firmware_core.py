"""The reference firmware's C core against the protocol page and the host's decoder: the
worked example byte for byte, the CRC's check value, the decoder frame for frame and counter
for counter on random streams, and a fuzz of the decoder under AddressSanitizer and UBSan."""
import random
import subprocess

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trms_bridge import firmware, protocol

WORKED_EXAMPLE = bytes.fromhex('a55a0110070014 40420f00 05020000 fdffffff b004 d4fe 0000 0600 2f14'
                               .replace(' ', ''))


def test_the_c_encoder_writes_the_protocol_pages_worked_example():
    s = protocol.Sensor(1000000, 517, -3, 1200, -300, 0, 6)
    frame = firmware.encode(protocol.SENSOR, 7, firmware.pack_sensor(s))
    assert frame == WORKED_EXAMPLE == protocol.encode(s, 7)
    assert firmware.crc16(b'123456789') == 0x29B1
    assert firmware.encode(protocol.SENSOR, 7, b'\x00' * 5) == b''     # wrong length: refused
    assert firmware.encode(0x77, 7, b'') == b''                         # unknown type


def test_the_ctypes_mirror_has_the_cores_limits():
    """The structures firmware.py passes to the core are sized by its header's limits."""
    import re
    header = (firmware.FIRMWARE / 'core' / 'trms_protocol.h').read_text()
    value = {k: int(v) for k, v in re.findall(r'#define TRMS_(\w+) (\d+)u', header)}
    assert value['MAX_PAYLOAD'] == firmware.CORE_MAX_PAYLOAD
    assert value['HEADER_SIZE'] + value['MAX_PAYLOAD'] + value['CRC_SIZE'] == \
        firmware.CORE_MAX_FRAME
    assert (value['HEADER_SIZE'], value['CRC_SIZE']) == (protocol.HEADER_SIZE, protocol.CRC_SIZE)
    assert firmware.CORE_MAX_PAYLOAD <= protocol.MAX_PAYLOAD


def frames(draw_bodies, seqs):
    return b''.join(protocol.encode(b, s) for b, s in zip(draw_bodies, seqs))


bodies = st.one_of(
    st.builds(protocol.Sensor, st.integers(0, 2**32 - 1), st.integers(-2**31, 2**31 - 1),
              st.integers(-2**31, 2**31 - 1), st.integers(-2**15, 2**15 - 1),
              st.integers(-2**15, 2**15 - 1), st.integers(0, 2**16 - 1),
              st.integers(0, 2**16 - 1)),
    st.builds(protocol.Actuator, st.integers(-2**15, 2**15 - 1), st.integers(-2**15, 2**15 - 1),
              st.integers(0, 255)),
    st.builds(protocol.Heartbeat, st.integers(0, 2**32 - 1)),
    st.builds(protocol.HelloRequest))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(bodies, st.integers(0, 2**16 - 1),
                          st.sampled_from(['intact', 'flip', 'cut', 'noise'])),
                max_size=12),
       st.randoms(use_true_random=False), st.integers(1, 7))
def test_the_c_decoder_gives_what_the_host_decoder_gives(parts, rnd, chunk):
    stream = bytearray()
    for body, seq, how in parts:
        frame = bytearray(protocol.encode(body, seq))
        if how == 'flip':
            frame[rnd.randrange(len(frame))] ^= 1 << rnd.randrange(8)
        elif how == 'cut':
            frame = frame[:rnd.randrange(len(frame))]
        elif how == 'noise':
            frame += bytes(rnd.choice([0xA5, 0x5A, 0x01, 0x10, rnd.randrange(256)])
                           for _ in range(rnd.randrange(6)))
        stream += frame
    host, device = protocol.FrameDecoder(), firmware.Decoder()
    want, got = [], []
    for i in range(0, len(stream), chunk):          # bytes as a serial port hands them over
        piece = bytes(stream[i:i + chunk])
        want += [(protocol.CODES[type(f.body)], f.seq,
                  f.body.FORMAT.pack(*(getattr(f.body, k) for k in f.body.__dataclass_fields__)))
                 for f in host.feed(piece)]
        got += device.feed(piece)
    assert got == want
    assert device.counters() == host.counters()


def test_the_decoder_survives_a_fuzz_under_the_sanitizers(tmp_path):
    exe = firmware.build('fuzz', tmp_path)
    for seed in (1, 2, 3):
        p = subprocess.run([str(exe), str(seed), '1500'], capture_output=True, text=True,
                           timeout=300)
        assert p.returncode == 0, p.stdout + p.stderr
        assert 'every check held' in p.stdout


def devices(seed=3):
    """The emulator's Python device and the C core's, on identical plants."""
    from trms_bridge.calibration import AxisCalibration, Calibration
    from trms_bridge.emulator import DeviceEmulator, build_plant
    cal = Calibration(AxisCalibration(4096, 1, 17), AxisCalibration(4096, -1, 0))
    plant = '{parameter_set: feedback_33_949, fidelity: full, noise_std: 0.0005}'
    return (DeviceEmulator(build_plant(plant, seed), cal, 1000, 50),
            firmware.FirmwareDevice(build_plant(plant, seed), cal, 1000, 50))


@pytest.mark.parametrize('seed', range(8))
def test_the_c_device_sends_and_applies_what_the_emulators_device_does(seed):
    """Sample by sample, the same bytes out and the same plant, whatever the host sends: valid
    ACTUATOR frames (over the limit too, with and without ENABLE), corrupt ones, HEARTBEATs
    (which must not feed the watchdog), HELLO_REQUESTs, and silences past the watchdog."""
    rnd = random.Random(seed)
    py, c = devices(seed)
    host_seq = 0
    silent_until = -1
    for k in range(500):
        assert c.measure() == py.measure(), k
        if k > silent_until and rnd.random() < 0.01:
            silent_until = k + rnd.choice([20, 49, 50, 51, 80])    # around the 50 ms watchdog
        data = b''
        if k > silent_until:
            what = rnd.random()
            if what < 0.8:
                body = protocol.Actuator(rnd.randrange(-4000, 4001), rnd.randrange(-4000, 4001),
                                         rnd.choice([1, 1, 1, 0, 3]))
            elif what < 0.9:
                body = protocol.Heartbeat(rnd.randrange(2**32))
            else:
                body = protocol.HelloRequest()
            data = bytearray(protocol.encode(body, host_seq))
            host_seq += 1
            if rnd.random() < 0.05:
                data[rnd.randrange(len(data))] ^= 0x10
            data = bytes(data)
        elif rnd.random() < 0.3:
            data = protocol.encode(protocol.Heartbeat(k), host_seq)      # no valid command
            host_seq += 1
        py.receive(data)
        c.receive(data)
        py.advance()
        c.advance()
    assert c.plant.state.tolist() == py.plant.state.tolist()
    assert c.decoder.counters() == py.decoder.counters()
    assert c.actuator_frames == py.actuator_frames


def test_the_c_device_latches_the_rigs_own_faults_until_clear():
    """The inputs a board reads (e-stop, limit, driver fault) force 0 V and latch until their
    cause is gone and an ACTUATOR frame carries CLEAR; the watchdog at timeout + one period."""
    import ctypes
    _, dev = devices()
    lib, d = firmware.library(), ctypes.byref(dev._d)
    out = []

    def period(t_us, inputs=0, frame=None):
        lib.trms_device_measure(d, t_us, 0, 0, inputs)
        sensor = [f for f in protocol.FrameDecoder().feed(dev._take())
                  if isinstance(f.body, protocol.Sensor)][-1].body
        if frame is not None:
            lib.trms_device_receive(d, frame, len(frame), t_us)
        m, t = ctypes.c_int16(), ctypes.c_int16()
        lib.trms_device_outputs(d, t_us, inputs, ctypes.byref(m), ctypes.byref(t))
        out.append((m.value, t.value))
        return sensor.status

    go = protocol.encode(protocol.Actuator(1200, -300, protocol.ACT_ENABLE), 0)
    assert period(0, frame=go) & protocol.ST_WATCHDOG       # nothing valid before this sample
    assert out[-1] == (1200, -300)
    assert period(1000, protocol.ST_ESTOP) & protocol.ST_ESTOP and out[-1] == (0, 0)
    assert period(2000, frame=go) & protocol.ST_ESTOP and out[-1] == (0, 0)    # latched
    clear = protocol.encode(protocol.Actuator(1200, -300, protocol.ACT_ENABLE
                                              | protocol.ACT_CLEAR), 1)
    assert period(3000, protocol.ST_ESTOP, frame=clear) & protocol.ST_ESTOP    # still pressed
    assert out[-1] == (0, 0)
    period(4000, frame=clear)                   # released, then cleared: driving again
    assert out[-1] == (1200, -300)
    # the watchdog: 50 ms after the last valid frame (at 4 ms) the outputs still hold; one
    # period later they are at 0 V
    period(54000)
    assert out[-1] == (1200, -300)
    assert period(55000) & protocol.ST_WATCHDOG and out[-1] == (0, 0)
