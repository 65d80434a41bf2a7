"""The process's bus (trms_common.node_bus): between the nodes of one process a message goes
through the bus and not the middleware; a reader the bus does not know (another process, here
another context: a participant of its own) gets every message through the middleware, and no
reader of the process gets one twice or out of order; the executor keeps its turns while the
bus is busy."""
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from trms_common import ros_messages
from trms_common.lifetime import StopRequest
from trms_common.node_bus import LocalPublisher, destroy_subscription
from trms_common.ros_executor import make_executor, teardown_nodes
from trms_common.ros_qos import SENSOR_QOS
from trms_common.ros_spinner import Spinner

pytestmark = pytest.mark.graph


def context(domain_id) -> Context:
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    return ctx


class Talker(Node):
    """Publishes ``/clock`` stamps 1, 2, ... through a LocalPublisher, one per executor turn
    of its timer (1 ms) once ``go`` is set, ``count`` of them; done once its readers have
    them all."""

    def __init__(self, ctx, count: int):
        super().__init__('talker', context=ctx)
        self.pub = LocalPublisher(self, Clock, '/clock', SENSOR_QOS)
        self.writer, self.count, self.sent = ros_messages.ClockWriter(), count, 0
        self.go, self.readers, self.done = False, [], False
        self.dds_calls = 0
        real = self.pub.publisher.publish

        def counted(msg):                       # what goes through the middleware
            self.dds_calls += 1
            real(msg)
        self.pub.publisher.publish = counted
        self.create_timer(0.001, self.tick)

    def tick(self):
        if self.go and self.sent < self.count:
            self.sent += 1
            self.pub.publish(self.writer.fill(self.sent))
        self.done = self.sent >= self.count and all(len(r.got) >= self.count
                                                    for r in self.readers)


class Listener(Node):
    """Keeps the stamps it receives: raw (bytes) or as Clock ros_messages."""

    def __init__(self, ctx, name: str, raw: bool):
        super().__init__(name, context=ctx)
        self.got = []
        read = ros_messages.clock_reader()
        if raw:
            self.create_subscription(Clock, '/clock',
                                     lambda data: self.got.append(stamp(read(data))),
                                     SENSOR_QOS, raw=True)
        else:
            self.create_subscription(Clock, '/clock', lambda m: self.got.append(stamp(m)),
                                     SENSOR_QOS)


def stamp(msg) -> int:
    return msg.clock.sec * 1_000_000_000 + msg.clock.nanosec


def wait_matched(pub, n, spin, timeout=5.0):
    end = time.monotonic() + timeout
    while pub.get_subscription_count() < n and time.monotonic() < end:
        spin()
    assert pub.get_subscription_count() == n


def run_on_the_bus(ex, nodes, talker, others, ctx) -> None:
    """Add the talker and ``others`` to the executor, wait until the talker's publisher
    matches them all, then let it talk until done under the process's spinner."""
    for n in (talker, *others):
        nodes.append(n)
        ex.add_node(n)
    wait_matched(talker.pub, len(others), lambda: ex.spin_once(timeout_sec=0.01))
    talker.go = True
    Spinner(ex, [talker, *others], StopRequest(), context=ctx).run()


def test_readers_in_the_process_get_each_message_once_and_the_middleware_carries_none(
        domain_id):
    ctx = context(domain_id)
    ex, nodes = make_executor(context=ctx), []
    try:
        talker = Talker(ctx, 200)
        a, b = Listener(ctx, 'raw_reader', raw=True), Listener(ctx, 'msg_reader', raw=False)
        talker.readers = [a, b]
        run_on_the_bus(ex, nodes, talker, [a, b], ctx)
        assert a.got == list(range(1, 201)) and b.got == list(range(1, 201))
        assert talker.dds_calls == 0 and not talker.pub.via_dds
        assert talker.pub.bus is None           # after the spinner: the middleware again
    finally:
        teardown_nodes(ex, nodes, ctx)


class FirstOnly(Node):
    """Reads the first message, then destroys its subscription (the reference's first
    measurement) through the bus's helper; talks on a topic of its own, so the bus knows it."""

    def __init__(self, ctx):
        super().__init__('first_only', context=ctx)
        self.got = []
        self.own = LocalPublisher(self, Clock, '/first_only', SENSOR_QOS)
        self.sub = self.create_subscription(Clock, '/clock', self.on_first, SENSOR_QOS,
                                            raw=True)

    def on_first(self, data):
        self.got.append(data)
        if self.sub is not None:
            destroy_subscription(self, self.sub)
            self.sub = None


def test_a_reader_of_the_process_that_goes_leaves_the_topic_on_the_bus(domain_id):
    """A subscription destroyed inside its own callback gets nothing more from the bus (it got
    a round of RECOUNT messages before the helper), and the topic stays on the bus although
    the middleware may match it a moment longer (the plant's measurement went through the
    middleware for whole runs)."""
    ctx = context(domain_id)
    ex, nodes = make_executor(context=ctx), []
    try:
        talker = Talker(ctx, 300)
        first, stays = FirstOnly(ctx), Listener(ctx, 'stays', raw=True)
        talker.readers = [stays]
        run_on_the_bus(ex, nodes, talker, [first, stays], ctx)
        assert len(first.got) == 1 and stays.got == list(range(1, 301))
        assert talker.dds_calls == 0 and not talker.pub.via_dds
    finally:
        teardown_nodes(ex, nodes, ctx)


def test_a_reader_outside_the_process_switches_the_topic_to_the_middleware_without_a_gap(
        domain_id):
    ctx, other = context(domain_id), context(domain_id)
    ex, nodes = make_executor(context=ctx), []
    outside_ex, outside_nodes = make_executor(context=other), []
    try:
        talker = Talker(ctx, 10 ** 6)
        local = Listener(ctx, 'local_reader', raw=True)
        talker.readers = [local]
        for n in (talker, local):
            nodes.append(n)
            ex.add_node(n)
        wait_matched(talker.pub, 1, lambda: ex.spin_once(timeout_sec=0.01))
        # Fifty messages through the bus, then a reader in another participant appears: the
        # topic moves to the middleware once the talker sees it matched.
        outside = None
        talker.go = True
        spinner = Spinner(ex, [talker, local], StopRequest(), context=ctx)
        end = time.monotonic() + 20.0
        while not talker.done and time.monotonic() < end:
            spinner.spin_once(0.01)
            if outside is None and talker.sent >= 50:
                outside = Listener(other, 'outside_reader', raw=False)
                outside_nodes.append(outside)
                outside_ex.add_node(outside)
            if outside is not None:
                outside_ex.spin_once(timeout_sec=0)
            if talker.pub.via_dds and talker.count > talker.sent + 100:
                talker.count = talker.sent + 100        # a hundred more after the switch
        assert talker.done
        sent = talker.sent
        while len(outside.got) < talker.dds_calls and time.monotonic() < end:
            outside_ex.spin_once(timeout_sec=0.01)
        assert local.got == list(range(1, sent + 1))        # once each, in order, no gap
        assert talker.pub.via_dds and 100 <= talker.dds_calls <= sent - 50
        # the outside reader: every message from the switch on
        assert outside.got == list(range(sent - talker.dds_calls + 1, sent + 1))
    finally:
        teardown_nodes(outside_ex, outside_nodes, other)
        teardown_nodes(ex, nodes, ctx)


class PingPong(Node):
    """``ping`` and ``pong`` answer each other through the bus without end (a lockstep chain),
    while a 5 ms timer counts its calls."""

    def __init__(self, ctx, name, out, inp, first=False):
        super().__init__(name, context=ctx)
        self.pub = LocalPublisher(self, Clock, out, SENSOR_QOS)
        self.writer, self.read = ros_messages.ClockWriter(), ros_messages.clock_reader()
        self.create_subscription(Clock, inp, self.on_message, SENSOR_QOS, raw=True)
        self.messages, self.ticks, self.first = 0, 0, first
        self.create_timer(0.005, self.tick)

    def on_message(self, data):
        self.messages += 1
        self.pub.publish(self.writer.fill(stamp(self.read(data)) + 1))

    def tick(self):
        self.ticks += 1
        if self.first:
            self.first = False
            self.pub.publish(self.writer.fill(1))


def test_the_executor_keeps_its_turns_while_the_bus_is_never_empty(domain_id):
    ctx = context(domain_id)
    ex, nodes = make_executor(context=ctx), []
    try:
        ping = PingPong(ctx, 'ping', '/ping', '/pong', first=True)
        pong = PingPong(ctx, 'pong', '/pong', '/ping')
        for n in (ping, pong):
            nodes.append(n)
            ex.add_node(n)
        wait_matched(ping.pub, 1, lambda: ex.spin_once(timeout_sec=0.01))
        wait_matched(pong.pub, 1, lambda: ex.spin_once(timeout_sec=0.01))
        spinner = Spinner(ex, [ping, pong], StopRequest(), context=ctx)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            spinner.spin_once(0.05)
        assert ping.messages > 1000                 # the chain ran on the bus ...
        assert ping.ticks >= 10 and pong.ticks >= 10    # ... and the timers with it
        assert spinner.bus.queue                    # it never stopped by itself
    finally:
        teardown_nodes(ex, nodes, ctx)
