"""The bag reader's bulk CDR decoder against rosbags' per-message decoder."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bag_messages import JS, JT, TS, T, joint_state, trajectory
from trms_common.cdr import decode_batch
from trms_common.layout import state_from_msg, stamp_to_ns


def columns_to_messages(batches, n, fields):
    """Per-message values out of the batches, in the original order."""
    out = [None] * n
    for idx, b in batches:
        for j, i in enumerate(idx):
            out[i] = tuple(np.asarray(f(b))[..., j].tolist() for f in fields)
    return out


def decoded_in_bulk(type_name, msgs) -> list:
    """``msgs`` serialized and decoded in bulk; every message in exactly one batch."""
    batches = decode_batch(type_name, [bytes(TS.serialize_cdr(m, type_name)) for m in msgs])
    assert sorted(np.concatenate([i for i, _ in batches]).tolist()) == list(range(len(msgs)))
    return batches


names = st.lists(st.sampled_from(['pitch', 'yaw', 'main_rotor', 'tail_rotor', 'x']),
                 min_size=0, max_size=4)
floats = st.floats(allow_nan=False, width=64)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1), names,
                          st.lists(floats, max_size=4), st.lists(floats, max_size=3),
                          st.sampled_from(['', 'base', 'a_longer_frame'])),
                min_size=1, max_size=12))
def test_bulk_joint_state_decode_equals_per_message_decode(rows):
    msgs = [joint_state(s, ns, nm, p, p[:1], p[::-1], frame=f) for s, ns, nm, p, _, f in rows]
    batches = decoded_in_bulk(JS, msgs)
    for idx, b in batches:
        for j, i in enumerate(idx):
            m = msgs[i]
            assert b.name == list(m.name)
            assert int(stamp_to_ns(b.header.stamp)[j]) == stamp_to_ns(m.header.stamp)
            for f in ('position', 'velocity', 'effort'):
                assert np.asarray(getattr(b, f))[:, j].tolist() == getattr(m, f).tolist()


def test_uniform_topic_is_one_batch_and_reads_like_the_nodes():
    names = ['pitch', 'yaw', 'main_rotor', 'tail_rotor', 'cross_reaction']
    rng = np.random.default_rng(3)
    msgs = [joint_state(k // 1000, (k % 1000) * 1_000_000, names, rng.normal(size=5),
                        rng.normal(size=5), []) for k in range(500)]
    raws = [bytes(TS.serialize_cdr(m, JS)) for m in msgs]
    (idx, batch), = decode_batch(JS, raws)
    got = np.column_stack(state_from_msg(batch))
    want = np.array([state_from_msg(m) for m in msgs])
    np.testing.assert_array_equal(got, want)
    assert stamp_to_ns(batch.header.stamp).tolist() == [k * 1_000_000 for k in range(500)]


def test_bulk_trajectory_decode_equals_per_message_decode():
    rng = np.random.default_rng(1)
    msgs = [trajectory(k, rng.normal(size=(2, 6))) for k in range(20)]
    raws = [bytes(TS.serialize_cdr(m, JT)) for m in msgs]
    (idx, b), = decode_batch(JT, raws)
    for j, m in enumerate(msgs):
        for p in (0, 1):
            for f in ('positions', 'velocities', 'accelerations'):
                assert getattr(b.points[p], f)[:, j].tolist() == \
                    getattr(m.points[p], f).tolist()
            assert b.points[p].time_from_start.nanosec[j] == m.points[p].time_from_start.nanosec


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1)),
                min_size=1, max_size=20))
def test_bulk_clock_decode_equals_per_message_decode(stamps):
    clock = 'rosgraph_msgs/msg/Clock'
    msgs = [T[clock](clock=T['builtin_interfaces/msg/Time'](sec=s, nanosec=n))
            for s, n in stamps]
    raws = [bytes(TS.serialize_cdr(m, clock)) for m in msgs]
    (idx, b), = decode_batch(clock, raws)          # one skeleton: a Clock has no lengths
    assert idx.tolist() == list(range(len(msgs)))
    assert b.clock.sec.tolist() == [m.clock.sec for m in msgs]
    assert b.clock.nanosec.tolist() == [m.clock.nanosec for m in msgs]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.lists(st.tuples(st.sampled_from(['', 's', 'pitch.s', 'a_long_label']),
                                             st.integers(0, 2**32 - 1),
                                             st.integers(0, 2**32 - 1)), max_size=3),
                          st.integers(0, 2**32 - 1), st.lists(floats, max_size=16)),
                min_size=1, max_size=10))
def test_bulk_multiarray_decode_equals_per_message_decode(rows):
    """The controller's state (std_msgs/Float64MultiArray): labels, sizes, offset, data."""
    fma = 'std_msgs/msg/Float64MultiArray'
    dim = T['std_msgs/msg/MultiArrayDimension']
    msgs = [T[fma](layout=T['std_msgs/msg/MultiArrayLayout'](
        dim=[dim(label=lb, size=sz, stride=sd) for lb, sz, sd in dims], data_offset=off),
        data=np.array(data, dtype=float)) for dims, off, data in rows]
    for idx, b in decoded_in_bulk(fma, msgs):
        for j, i in enumerate(idx):
            m = msgs[i]
            assert [d.label for d in b.layout.dim] == [d.label for d in m.layout.dim]
            assert [int(np.asarray(d.size)[j]) for d in b.layout.dim] == \
                [d.size for d in m.layout.dim]
            assert [int(np.asarray(d.stride)[j]) for d in b.layout.dim] == \
                [d.stride for d in m.layout.dim]
            assert int(np.asarray(b.layout.data_offset)[j]) == m.layout.data_offset
            assert np.asarray(b.data)[:, j].tolist() == m.data.tolist()


def test_a_type_without_bulk_schema_or_a_garbled_message_is_refused():
    assert decode_batch('std_msgs/msg/String', [b'\x00\x01\x00\x00']) is None
    with pytest.raises(ValueError):
        decode_batch(JS, [b'\x00\x01\x00\x00\xff\xff'])
