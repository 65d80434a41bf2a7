"""The reference firmware's C core against the protocol page and the host's decoder: the
worked example byte for byte, the CRC's check value, the decoder frame for frame and counter
for counter on random streams, and a fuzz of the decoder under AddressSanitizer and UBSan."""
import subprocess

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
