"""The hot path's CDR bytes are the messages' own: a writer's bytes equal the serialized
message object, and a raw reader gives what the layout readers give on the deserialized
message, also for a message of another skeleton (another publisher)."""
import math
import random

from builtin_interfaces.msg import Duration
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from trms_common import ros_messages
from trms_common.layout import ANGLE_NAMES, ROTOR_NAMES, STATE_JOINTS, reference_from_msg
from trms_control.ros_control_messages import ReferenceWriter, StateArrayWriter, reference_reader

rng = random.Random(4)


def stamp():
    return rng.randrange(0, 10**12)


def same(a, b):
    return all((math.isnan(x) and math.isnan(y)) or x == y for x, y in zip(a, b))


def test_joint_state_writers_write_what_serializing_the_message_writes():
    for writer, names, field in ((ros_messages.measurement_writer(), ANGLE_NAMES, 'position'),
                                 (ros_messages.command_writer(), ROTOR_NAMES, 'effort')):
        for _ in range(20):
            s, v = stamp(), [rng.uniform(-3, 3), rng.uniform(-3, 3)]
            msg = JointState(name=list(names))
            msg.header.stamp = ros_messages.ns_to_stamp(s)
            setattr(msg, field, v)
            back = deserialize_message(writer.fill(s, v), JointState)
            assert (back.name, back.header) == (msg.name, msg.header)
            assert list(getattr(back, field)) == v
            assert not back.velocity       # the other fields stay empty


def test_state_reference_clock_and_controller_state_writers_match_the_messages():
    x = [rng.uniform(-1, 1) for _ in range(7)]
    s = stamp()
    msg = JointState(name=list(STATE_JOINTS))
    msg.header.stamp = ros_messages.ns_to_stamp(s)
    msg.position = [x[0], x[2], math.nan, math.nan, x[6]]
    msg.velocity = [x[1], x[3], x[4], x[5], math.nan]
    raw = ros_messages.StateWriter().fill(s, x)
    back = deserialize_message(raw, JointState)
    assert same(back.position, msg.position) and same(back.velocity, msg.velocity)
    assert back.name == msg.name and back.header.stamp == msg.header.stamp

    clock = Clock()
    clock.clock = ros_messages.ns_to_stamp(s)
    assert deserialize_message(ros_messages.ClockWriter().fill(s), Clock) == clock

    period = 1_000_000
    now = ((0.1, 0.2, 0.3, 0.4), (0.5, 0.6, 0.7, 0.8))
    nxt = ((1.1, 1.2, 1.3, 1.4), (1.5, 1.6, 1.7, 1.8))
    ref = deserialize_message(ReferenceWriter(period).fill(s, now, nxt), JointTrajectory)
    assert ref.joint_names == ANGLE_NAMES and ref.points[1].time_from_start == Duration(
        sec=0, nanosec=period)
    assert reference_from_msg(ref) == (s, ((0.1, 0.2, 0.3), (0.5, 0.6, 0.7)),
                                       ((1.1, 1.2, 1.3), (1.5, 1.6, 1.7)), 1e-3)

    arr = deserialize_message(StateArrayWriter(('a', 'b')).fill(s, (1.0, 2)), Float64MultiArray)
    assert [d.label for d in arr.layout.dim] == ['stamp_s', 'a', 'b']
    assert list(arr.data) == [s * 1e-9, 1.0, 2.0]


def test_every_writer_s_bytes_are_whole_messages_for_an_independent_reader():
    from trms_analysis.bagwriter import typestore
    ts, s = typestore(), stamp()
    joint = 'sensor_msgs/msg/JointState'
    for raw, t in ((ros_messages.measurement_writer().fill(s, (0.1, 0.2)), joint),
                   (ros_messages.command_writer().fill(s, (0.1, 0.2)), joint),
                   (ros_messages.StateWriter().fill(s, (0.1,) * 7), joint),
                   (ros_messages.ClockWriter().fill(s), 'rosgraph_msgs/msg/Clock'),
                   (ReferenceWriter(10**6).fill(s, ((1, 2, 3), (4, 5, 6)), ((1, 2, 3), (4, 5, 6))),
                    'trajectory_msgs/msg/JointTrajectory'),
                   (StateArrayWriter(('a', 'bb')).fill(s, (1, 2)),
                    'std_msgs/msg/Float64MultiArray')):
        ts.deserialize_cdr(raw, t)      # rosbags: the message ends where its bytes do


def test_raw_readers_read_like_the_layout_readers_also_for_another_skeleton():
    s = stamp()
    read = ros_messages.measurement_reader()
    view = read(ros_messages.measurement_writer().fill(s, (0.25, -0.5)))
    # the fast path (a view, not a message), though reader and writer serialized their
    # prototypes apart (the alignment gaps hold whatever each serializer left there)
    assert not isinstance(view, JointState)
    assert ros_messages.angles(view) == (0.25, -0.5)
    assert ros_messages.stamp_to_ns(view.header.stamp) == s
    # another publisher: names reordered and a frame id -> deserialized, read by name
    other = JointState(name=['yaw', 'pitch'], position=[-0.5, 0.25])
    other.header.frame_id = 'rig'
    other.header.stamp = ros_messages.ns_to_stamp(s)
    msg = read(serialize_message(other))
    assert isinstance(msg, JointState) and ros_messages.angles(msg) == (0.25, -0.5)

    assert not isinstance(read(serialize_message(JointState(name=list(ANGLE_NAMES),
                                                            position=[1.0, 2.0]))), JointState)

    x = tuple(rng.uniform(-1, 1) for _ in range(7))
    state = ros_messages.state_reader()(ros_messages.StateWriter().fill(s, x))
    assert ros_messages.state_from_msg(state) == x
    # a state from another publisher, its joints in another order, reads by name
    names = ['cross_reaction', 'tail_rotor', 'yaw', 'main_rotor', 'pitch']
    pos = {'pitch': x[0], 'yaw': x[2], 'main_rotor': math.nan, 'tail_rotor': math.nan,
           'cross_reaction': x[6]}
    vel = {'pitch': x[1], 'yaw': x[3], 'main_rotor': x[4], 'tail_rotor': x[5],
           'cross_reaction': math.nan}
    other = JointState(name=names, position=[pos[n] for n in names],
                       velocity=[vel[n] for n in names])
    assert ros_messages.state_from_msg(other) == x
    u = ros_messages.command_reader()(ros_messages.command_writer().fill(s, (1.5, -2.0)))
    assert ros_messages.efforts(u) == (1.5, -2.0)
    clock = ros_messages.clock_reader()(ros_messages.ClockWriter().fill(s))
    assert ros_messages.stamp_to_ns(clock.clock) == s

    period = 2_000_000
    now, nxt = ((1, 2, 3), (4, 5, 6)), ((7, 8, 9), (10, 11, 12))
    raw = ReferenceWriter(period).fill(s, now, nxt)
    for reader in (reference_reader(period), reference_reader(1_000_000)):
        assert reference_from_msg(reader(raw)) == reference_from_msg(
            deserialize_message(raw, JointTrajectory))
