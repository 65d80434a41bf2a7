"""The recorder node in the test's own process (no spinning: its taps only queue): what a
topic's first message costs it, and that a take keeps to its deadline when a topic is new."""
import time
from collections import deque

import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.signals import SignalHandlerOptions
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState

from trms_analysis import bagwriter
from trms_analysis.recorder_node import REGISTER_NS, RecorderNode
from trms_common.ros_executor import shutdown_context

pytestmark = pytest.mark.graph


@pytest.fixture
def context(domain_id):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    yield ctx
    shutdown_context(ctx)


def wait_queued(recorder, topic, timeout=5.0):
    """Take until ``topic``'s message is in the backlog (without writing: a past deadline)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        recorder.take(deadline_ns=0)
        if any(item[2] == topic for item in recorder.backlog):
            return
        time.sleep(0.01)
    raise AssertionError(f'no message on {topic} reached the recorder')


def test_a_new_topic_enters_the_bag_within_the_takes_deadline_and_without_the_message_store(
        context, tmp_path, monkeypatch):
    bag = tmp_path / 'bag'
    recorder = RecorderNode(context=context, parameter_overrides=[
        Parameter('bag', value=str(bag)), Parameter('discover', value=False)])

    # The message store (60 ms to load, the definitions and hashes) is done with before the
    # run: a first message must not need it.
    def no_store():
        raise AssertionError('the message store was needed on the run\'s path')
    monkeypatch.setattr(bagwriter, 'typestore', no_store)
    talker = rclpy.create_node('talker', namespace='trms', context=context)
    try:
        pub = talker.create_publisher(JointState, '/trms/measurement', QoSProfile(
            depth=7, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        end = time.monotonic() + 5.0
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            time.sleep(0.01)
        # In a realtime container the spinner gives the recorder's takes their deadlines and
        # runs its slack queue (slack.in_slack); here the test does.
        recorder.slack_queue = slack = deque()
        pub.publish(JointState(name=['pitch', 'yaw'], position=[0.1, -0.2]))
        wait_queued(recorder, '/trms/measurement')
        # Less time left than entering a topic takes: the take leaves it, and its message,
        # to the slack queue, once however many takes come before it runs.
        recorder.take(deadline_ns=time.monotonic_ns() + REGISTER_NS // 2)
        recorder.take(deadline_ns=time.monotonic_ns() + REGISTER_NS // 2)
        assert '/trms/measurement' not in recorder.writer.topics
        assert recorder.writer.message_count == 0 and len(recorder.backlog) == 1
        assert len(slack) == 1
        cost_ns, _, enter = slack.popleft()
        assert cost_ns == REGISTER_NS
        enter()
        assert '/trms/measurement' in recorder.writer.topics
        recorder.take(deadline_ns=time.monotonic_ns() + REGISTER_NS // 2)
        assert recorder.writer.message_count == 1 and not recorder.backlog
        # Time enough: a take enters a topic itself.
        pub2 = talker.create_publisher(JointState, '/trms/command', 10)
        while pub2.get_subscription_count() == 0 and time.monotonic() < end + 5.0:
            time.sleep(0.01)
        pub2.publish(JointState(name=['main', 'tail'], effort=[1.0, 2.0]))
        wait_queued(recorder, '/trms/command')
        assert not slack                # a take past its deadline queues nothing
        recorder.take(deadline_ns=time.monotonic_ns() + 50 * REGISTER_NS)
        assert recorder.writer.message_count == 2 and not recorder.backlog
        recorder.close()
    finally:
        talker.destroy_node()
        recorder.destroy_node()
    monkeypatch.undo()
    with AnyReader([bag]) as reader:
        conns = {c.topic: c for c in reader.connections}
        got = [(c.topic, reader.deserialize(raw, c.msgtype).position.tolist())
               for c, _, raw in reader.messages()]
    assert got[0] == ('/trms/measurement', [0.1, -0.2])
    assert [t for t, _ in got] == ['/trms/measurement', '/trms/command']
    offers = conns['/trms/measurement'].ext.offered_qos_profiles
    assert [o.durability.name for o in offers] == ['TRANSIENT_LOCAL']   # from the graph


def test_a_discovered_topic_is_prepared_too(context, tmp_path, monkeypatch):
    from std_msgs.msg import Float64
    bag = tmp_path / 'bag'
    recorder = RecorderNode(context=context, parameter_overrides=[
        Parameter('bag', value=str(bag)), Parameter('discover', value=False)])
    talker = rclpy.create_node('talker', namespace='trms', context=context)
    try:
        pub = talker.create_publisher(Float64, '/trms/extra', 10)
        end = time.monotonic() + 5.0
        while '/trms/extra' not in recorder.taps.subs and time.monotonic() < end:
            recorder.discover()             # the discovery timer's work, called here
            time.sleep(0.05)
        assert '/trms/extra' in recorder.taps.subs
        monkeypatch.setattr(bagwriter, 'typestore', lambda: pytest.fail('store needed'))
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            time.sleep(0.01)
        pub.publish(Float64(data=2.5))
        wait_queued(recorder, '/trms/extra')
        recorder.take()
        assert recorder.writer.topics['/trms/extra']['count'] == 1
        recorder.close()
    finally:
        talker.destroy_node()
        recorder.destroy_node()


def test_a_full_chunk_is_ended_in_the_slack_queue_when_the_takes_are_short(
        context, tmp_path):
    """The rig path's takes have 0.25-0.3 ms: less than ending a chunk may take. The chunk's
    end goes to the slack queue (once), the messages on into the open chunk, and nothing
    waits for a slack that never comes (it did: the whole run stayed in memory)."""
    bag = tmp_path / 'bag'
    recorder = RecorderNode(context=context, parameter_overrides=[
        Parameter('bag', value=str(bag)), Parameter('discover', value=False),
        Parameter('chunk_size', value=1024)])
    recorder.slack_queue = slack = deque()
    talker = rclpy.create_node('talker', namespace='trms', context=context)
    mcap = bag / f'{bag.name}_0.mcap'
    try:
        pub = talker.create_publisher(JointState, '/trms/measurement', 100)
        end = time.monotonic() + 5.0
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            time.sleep(0.01)
        pub.publish(JointState(name=['pitch', 'yaw'], position=[0.0, 0.0]))
        wait_queued(recorder, '/trms/measurement')
        recorder.take()                 # time enough: the topic enters, the message is written
        assert not slack                # time enough: nothing was left to the queue
        size = mcap.stat().st_size
        for k in range(20):             # ~2 KiB: the 1 KiB chunk fills (not its 4 KiB limit)
            pub.publish(JointState(name=['pitch', 'yaw'], position=[0.01 * k, 0.0]))
        while recorder.writer.message_count < 21 and time.monotonic() < end:
            recorder.take(deadline_ns=time.monotonic_ns() + recorder.chunk_end_ns // 2)
            time.sleep(0.005)
        assert recorder.writer.message_count == 21 and not recorder.backlog
        assert recorder.writer.chunk_full
        assert len(slack) == 1          # the chunk's end, once
        cost_ns, _, end_chunk = slack.popleft()
        assert cost_ns == recorder.chunk_end_ns
        end_chunk()
        assert not recorder.writer.chunk_full
        recorder.writer._fh.flush()
        assert mcap.stat().st_size > size + 2000
        recorder.close()
    finally:
        talker.destroy_node()
        recorder.destroy_node()
    with AnyReader([bag]) as reader:
        assert sum(1 for _ in reader.messages()) == 21


def test_the_recorder_announces_its_taps_as_its_readers(context, tmp_path):
    """A source's start gate waits for the links among the nodes it names, from what each
    announces (trms_common.ros_ready). The recorder reads through taps on a helper node: they
    are its readers, so the gate waits until they are matched, and a graph started by hand
    records from sample 0 (a recorder announcing no reader let the plant start before its
    taps had found the reference node's writer: the bag's first references were missing)."""
    from trms_common.ros_ready import endpoints
    recorder = RecorderNode(context=context, parameter_overrides=[
        Parameter('bag', value=str(tmp_path / 'bag')), Parameter('discover', value=False)])
    talker = rclpy.create_node('talker', namespace='trms', context=context)
    try:
        said = {topic: matched for kind, topic, matched in endpoints(recorder)
                if kind == 'reader'}
        assert set(recorder.taps.subs) - {'/trms/ready'} <= set(said)
        assert said['/trms/reference'] == 0
        cls = recorder.taps.subs['/trms/reference'].msg_type
        pub = talker.create_publisher(cls, '/trms/reference', 10)
        end = time.monotonic() + 5.0
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            time.sleep(0.01)
        assert dict((t, m) for k, t, m in endpoints(recorder))['/trms/reference'] == 1
        recorder.close()
    finally:
        talker.destroy_node()
        recorder.destroy_node()
