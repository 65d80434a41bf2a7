"""What a replay sends and when: merge order, pacing, /clock, refused topics (no ROS)."""
import struct

import numpy as np
import pytest

from trms_analysis.bag import Bag, BagError
from trms_analysis.bagwriter import typestore
from trms_analysis.replay import Playlist, clock_cdr

TS = typestore()
T = TS.types
JS = 'sensor_msgs/msg/JointState'


def measurement(stamp_ns):
    sec, ns = divmod(stamp_ns, 1_000_000_000)
    m = T[JS](header=T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=ns), frame_id=''),
        name=['pitch', 'yaw'], position=np.zeros(2), velocity=np.zeros(0),
        effort=np.zeros(0))
    return bytes(TS.serialize_cdr(m, JS))


def bag(with_clock: bool) -> Bag:
    b = Bag(path='mem')
    b.types = {'/trms/measurement': JS, '/trms/command': JS,
               '/clock': 'rosgraph_msgs/msg/Clock'}
    # realtime-like: sample k at 5 s + k ms, received 100 us later; commands 300 us later
    b.messages['/trms/measurement'] = [(10_000 + k * 1_000_000,
                                        measurement(5_000_000_000 + k * 1_000_000))
                                       for k in range(5)]
    b.messages['/trms/command'] = [(10_300 + k * 1_000_000, b'c%d' % k) for k in range(5)]
    b.messages['/clock'] = ([(9_000 + k * 1_000_000, clock_cdr(k * 1_000_000))
                             for k in range(5)] if with_clock else [])
    return b


def test_messages_merge_in_recorded_order_with_offsets():
    pl = Playlist.from_bag(bag(False), ['/trms/measurement', '/trms/command'], clock='none')
    assert pl.topics[:4] == ['/trms/measurement', '/trms/command'] * 2
    assert pl.offsets_ns[:4].tolist() == [0, 300, 1_000_000, 1_000_300]
    assert '/clock' not in pl.types


def test_pacing_follows_the_rate():
    pl = Playlist.from_bag(bag(False), ['/trms/measurement', '/trms/command'], clock='none')
    assert pl.due(0, 0.0, 1.0) == 1                      # offset 0 is due at once
    assert pl.due(0, 1_000_000.0, 1.0) == 3              # ... up to offset 1 ms
    assert pl.due(0, 1_000_000.0, 2.0) == 5              # twice as fast: up to 2 ms
    assert pl.due(7, 0.0, 1.0) == 7                      # never goes back


def test_a_lockstep_bag_is_paced_by_its_simulated_time_not_by_the_recording_speed():
    """A lockstep run that stepped three times faster than real time (received every 1/3 ms)
    replays at its own pace: sample k (and what came with it) k ms after the start, at rate 1;
    with or without /clock among the replayed topics."""
    b = bag(True)
    for topic in ('/clock', '/trms/measurement', '/trms/command'):
        b.messages[topic] = [(t // 3, raw) for t, raw in b.messages[topic]]
    for clock in ('bag', 'none'):
        pl = Playlist.from_bag(b, ['/trms/measurement', '/trms/command'], clock=clock)
        mine = [o for o, t in zip(pl.offsets_ns.tolist(), pl.topics) if t != '/clock']
        assert mine == [k * 1_000_000 for k in range(5) for _ in (0, 1)]
        assert pl.due(0, 2_000_000.0, 1.0) < len(pl) <= pl.due(0, 4_000_000.0, 1.0)


def test_recorded_clock_is_replayed_and_a_missing_one_is_made_from_the_stamps():
    pl = Playlist.from_bag(bag(True), ['/trms/measurement'])
    clocks = [p for t, p in zip(pl.topics, pl.payloads) if t == '/clock']
    assert clocks == [clock_cdr(k * 1_000_000) for k in range(5)]
    pl = Playlist.from_bag(bag(False), ['/trms/measurement'])
    assert pl.topics[:2] == ['/clock', '/trms/measurement']       # each clock just before
    stamps = [struct.unpack_from('<iI', p, 4) for t, p in zip(pl.topics, pl.payloads)
              if t == '/clock']
    assert stamps == [(5, k * 1_000_000) for k in range(5)]


def test_a_topic_the_bag_lacks_is_refused():
    with pytest.raises(BagError, match='nothing recorded on /trms/state/estimate'):
        Playlist.from_bag(bag(True), ['/trms/state/estimate'])
    with pytest.raises(ValueError):
        Playlist.from_bag(bag(True), None, clock='wall')
