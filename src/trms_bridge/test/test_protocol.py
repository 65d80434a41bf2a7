"""The serial protocol: round trips, CRC, and a decoder that survives any corruption."""
import math
import random
import struct

from hypothesis import given, settings
from hypothesis import strategies as st

from trms_bridge import protocol as pr

u16, u32 = st.integers(0, 2**16 - 1), st.integers(0, 2**32 - 1)
i16, i32 = st.integers(-2**15, 2**15 - 1), st.integers(-2**31, 2**31 - 1)
u8 = st.integers(0, 255)
bodies = st.one_of(
    st.builds(pr.Sensor, u32, i32, i32, i16, i16, u16, u16),
    st.builds(pr.Actuator, i16, i16, u8),
    st.builds(pr.Heartbeat, u32),
    st.builds(pr.Hello, u8.filter(lambda v: True), u8, u8, u8, u16, u16, u16, u16),
    st.just(pr.HelloRequest()))


def test_crc_is_crc16_ccitt_false():
    assert pr.crc16(b'123456789') == 0x29B1       # the catalogue check value
    assert pr.crc16(b'') == 0xFFFF


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(bodies, u16), min_size=1, max_size=20))
def test_every_frame_type_round_trips(frames):
    dec = pr.FrameDecoder()
    stream = b''.join(pr.encode(b, s) for b, s in frames)
    got = dec.feed(stream)
    assert [(f.body, f.seq) for f in got] == list(frames)
    assert dec.crc_errors == dec.bad_headers == dec.skipped_bytes == 0


@settings(max_examples=300, deadline=None)
@given(st.lists(st.builds(pr.Sensor, u32, i32, i32, i16, i16, u16, u16), min_size=3,
                max_size=30),
       st.data())
def test_corruption_is_detected_counted_dropped_and_the_stream_resynchronises(sensors, data):
    frames = [pr.encode(s, k) for k, s in enumerate(sensors)]
    bad = set(data.draw(st.sets(st.integers(0, len(frames) - 2), max_size=len(frames) // 2)))
    stream = bytearray()
    for k, f in enumerate(frames):
        if k in bad:
            kind = data.draw(st.sampled_from(['flip', 'truncate', 'garbage']))
            f = bytearray(f)
            if kind == 'flip':
                i = data.draw(st.integers(2, len(f) - 1))
                f[i] ^= data.draw(st.integers(1, 255))
            elif kind == 'truncate':
                f = f[:data.draw(st.integers(1, len(f) - 1))]
            else:
                f = bytearray(data.draw(st.binary(min_size=1, max_size=40))) + f
                bad.discard(k)          # garbage before an intact frame: that frame survives
            f = bytes(f)
        stream += f
    dec = pr.FrameDecoder()
    # arbitrary chunking, as a serial port delivers it
    got, pos = [], 0
    while pos < len(stream):
        n = data.draw(st.integers(1, 64))
        got += dec.feed(bytes(stream[pos:pos + n]))
        pos += n
    seqs = [f.seq for f in got]
    good = [k for k in range(len(frames)) if k not in bad]
    # No corrupt frame is ever accepted: a frame is accepted only where its bytes as sent
    # stand whole in the stream (a frame cut short whose next fragment happens to be its
    # missing tail is whole again), and everything intact that follows is recovered, except
    # a frame the corruption's leftovers happened to swallow.
    assert all(frames[k] in stream for k in seqs)
    assert [got[i].body for i in range(len(got))] == [sensors[k] for k in seqs]
    assert len(seqs) >= len(good) - len(bad)
    assert seqs[-1] == len(frames) - 1
    if bad:
        assert dec.crc_errors + dec.bad_headers + dec.skipped_bytes > 0
    assert dec.seq_gaps == len(frames) - len(got) - (seqs[0] if seqs else 0)


@settings(max_examples=500, deadline=None)
@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6)),
       st.floats(min_value=0.1, max_value=30.0))
def test_nothing_unclamped_or_non_finite_reaches_the_wire(u, u_max):
    mv = pr.volts_to_mv(u, u_max)
    frame = pr.encode(pr.Actuator(mv, mv, pr.ACT_ENABLE), 1)
    (f,) = pr.FrameDecoder().feed(frame)
    for v in (f.body.main_mv, f.body.tail_mv):
        assert abs(v) <= u_max * 1000 + 1e-9
        if math.isfinite(u) and abs(u) <= u_max:
            assert abs(v - u * 1000) < 1.0      # rounded, floored at the limit
        if not math.isfinite(u):
            assert v == 0


def test_a_wrong_version_or_length_is_a_bad_header_and_is_skipped():
    good = pr.encode(pr.Heartbeat(5), 9)
    wrong = bytearray(good)
    wrong[2] = 2                        # protocol version 2
    wrong_len = bytearray(good)
    wrong_len[6] = 9
    dec = pr.FrameDecoder()
    got = dec.feed(bytes(wrong) + bytes(wrong_len) + good)
    assert [f.body for f in got] == [pr.Heartbeat(5)] and dec.bad_headers == 2
    assert struct.unpack_from('<H', good, 4) == (9,)


def test_the_worked_example_of_the_protocol_document():
    """docs/bridge-protocol.md prints these bytes; keep the two in step."""
    from pathlib import Path
    doc = (Path(__file__).resolve().parents[3] / 'docs' / 'bridge-protocol.md').read_text()
    frame = pr.encode(pr.Sensor(1000000, 517, -3, 1200, -300, 0, 6), 7)
    assert '  '.join([' '.join(f'{b:02x}' for b in part) for part in (
        frame[:7], frame[7:11], frame[11:15], frame[15:19], frame[19:21], frame[21:23],
        frame[23:25], frame[25:27], frame[27:])]) in doc


def test_sequence_gaps_count_across_frame_types_as_the_sender_numbers_them():
    frames = [pr.encode(pr.Hello(1, 1, 0, 0, 1000, 50, 4096, 4096), 0),
              pr.encode(pr.Sensor(0, 0, 0, 0, 0, 0, 0), 1),
              pr.encode(pr.Heartbeat(3), 2),
              pr.encode(pr.Sensor(1000, 0, 0, 0, 0, 0, 0), 3)]
    dec = pr.FrameDecoder()
    dec.feed(b''.join(frames))
    assert dec.seq_gaps == 0 and dec.frames == 4
    dec = pr.FrameDecoder()
    dec.feed(frames[0] + frames[1] + frames[3])     # the heartbeat lost on the way
    assert dec.seq_gaps == 1


def test_crc_equals_the_bitwise_definition():
    """CRC-16/CCITT-FALSE bit by bit (MSB first), against the module's on random frames."""
    def bitwise(data, crc=0xFFFF):
        for byte in data:
            crc ^= byte << 8
            for _ in range(8):
                crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
        return crc
    rng = random.Random(7)
    for n in (0, 1, 2, 17, 64):
        data = bytes(rng.randrange(256) for _ in range(n))
        assert pr.crc16(data) == bitwise(data)
