"""Delivery between the nodes of one process without the middleware: the rclpy counterpart of
rclcpp's intra-process communication, for the container.

A message from one node of the container to another otherwise goes through Fast DDS inside
the process (the writer's history, the reader's history, the executor's event queue, a take):
in a lockstep container that was half of the thread's time (docs/performance.md). With the
bus, a :class:`LocalPublisher` whose every matched reader is a subscription of the same
process hands its CDR bytes to those readers' callbacks itself, in order, on the spinner's
thread, and the middleware carries nothing. The nodes, their subscriptions and the topics are
unchanged: every subscription still exists in the middleware (so start gates, ``ros2 topic
info`` and a publisher's matched count see it, and a publisher in another process still
reaches it), and the bytes are those the middleware would have carried.

The rule, per publisher: it counts its matched readers (the middleware's figure, looked at
again every ``RECOUNT`` messages) and the readers the bus knows on its topic in the process
(every subscription of the spinner's nodes, rescanned when the count changes, and the taps a
node offers through ``local_readers()``, the recorder's). As long as the middleware matches no
reader the bus does not know, the message goes through the bus. Once it does (a reader in
another process: a recorder of its own, ``ros2 topic echo``, the other host), the publisher
publishes through the middleware from then on, as without the bus, and the readers in the
process get it from there: a reader outside is never left out, and there is one way at a
time, so no reader gets a message twice. That switch is for good (switching back could let a
message through the bus overtake one still in the middleware's queues) and keeps the order:
the first message through the middleware waits behind what the bus still holds. A
subscription of the process that goes (destroyed by its node) is still matched by the
middleware for a moment: the bus counts it as the reader of the process it was for
``LEFT_GRACE_NS``, so its going does not look like a reader outside.

The bus runs only under a :class:`~trms_common.ros_spinner.Spinner` (``trms_container``,
``run_node``): a node spun any other way publishes through the middleware, as any rclpy node.
A subscription with message info in its callback is not the bus's (it needs the middleware's
times): a reader the bus does not know.
"""
from __future__ import annotations

import time
from collections import deque

from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rclpy.time_source import TimeSource
from rosgraph_msgs.msg import Clock

from .ros_messages import clock_reader

# How often a publisher on the bus asks the middleware for its matched readers (a call of
# 2 us): every this many messages. A reader in another process that joins a running graph
# starts up to this many messages later than it would without the bus; a reader there
# before the first message (every reader a start gate waits for) misses nothing. One that
# joins just as a subscription of the process goes may start up to LEFT_GRACE_NS later.
RECOUNT = 16
# How long the middleware may go on matching a subscription of the process after the bus saw
# it go (rclpy destroys a subscription only once the executor lets go of its handle: the
# reference's first-measurement reader, destroyed in its own callback, was still matched
# milliseconds later, and the plant's measurement went through the middleware for the whole
# run). Meanwhile the publisher counts it as the reader it was, not as one outside.
LEFT_GRACE_NS = 2_000_000_000
_DEFERRED = object()        # a queue entry: a publication through the middleware, in turn
# A LocalPublisher's ``at_once``: its message reaches the readers of the process inside
# publish(), ahead of what the bus holds (AHEAD: the controller's command, whose readers need
# nothing else first), or after the bus has delivered what it held (IN_ORDER: a sample or
# an estimate, whose readers need the reference and the applied voltage published before;
# published inside a delivery while the bus holds something, it goes in turn).
AHEAD, IN_ORDER = 'ahead', 'in order'


def _clock_reader(callback):
    """A node's sim-time clock (rclpy's TimeSource) from ``/clock``'s bytes: the stamp, read
    through the topic's skeleton, into a message the bus keeps (the callback keeps the time,
    not the message), where deserializing one cost 10-18 us, two per lockstep step."""
    msg, read = Clock(), clock_reader()
    stamp = msg.clock

    def deliver(data, _sent):
        got = read(data).clock
        stamp.sec, stamp.nanosec = got.sec, got.nanosec
        callback(msg)
    return deliver


def _callback_reader(sub):
    """What the bus calls for a subscription: ``fn(data, sent_ns)``, or None for a callback
    that takes message info (the middleware's)."""
    if getattr(sub, '_callback_type', None) is Subscription.CallbackType.WithMessageInfo:
        return None
    callback = sub.callback
    if sub.raw:
        return lambda data, _sent, cb=callback: cb(data)
    if sub.msg_type is Clock and isinstance(getattr(callback, '__self__', None), TimeSource):
        return _clock_reader(callback)
    cls = sub.msg_type
    return lambda data, _sent, cb=callback: cb(deserialize_message(data, cls))


class LocalBus:
    """The in-process readers of a spinner's nodes, by topic, and the queue of deliveries to
    them (see the module docstring). :meth:`drain` delivers what is queued; the spinner calls
    it between the executor's events."""

    def __init__(self, nodes=()):
        self.nodes = list(nodes)
        self.queue = deque()
        self.readers: dict = {}
        self.subscriptions: dict = {}   # topic -> the subscriptions the bus serves on it
        self.left: dict = {}            # topic -> (subscriptions gone, until when, monotonic ns)
        self.generation = 0
        self.draining = 0               # deliveries under way (drain() or at once; they nest)
        self.rescan()

    def rescan(self) -> None:
        """Every reader the bus can serve: the nodes' subscriptions (created since, too:
        a node may subscribe once its outputs are matched) and their ``local_readers()``."""
        readers: dict = {}
        served: dict = {}
        for n in self.nodes:
            subs = getattr(n, 'subscriptions', None)
            for sub in (subs if subs is not None else ()):
                fn = _callback_reader(sub)
                if fn is not None:
                    readers.setdefault(sub.topic_name, []).append(fn)
                    served.setdefault(sub.topic_name, set()).add(sub)
            extra = getattr(n, 'local_readers', None)
            for topic, fn in (extra() if extra is not None else ()):
                readers.setdefault(topic, []).append(fn)
        now = time.monotonic_ns()
        for topic, subs in self.subscriptions.items():
            gone = len(subs - served.get(topic, set()))
            if gone:
                self.left[topic] = (self.leaving(topic, now) + gone, now + LEFT_GRACE_NS)
        self.readers, self.subscriptions = readers, served
        self.generation += 1        # publishers take their topic's new list

    def leaving(self, topic: str, now_ns: int) -> int:
        """Subscriptions of the process that left ``topic`` less than ``LEFT_GRACE_NS`` ago,
        which the middleware may still match."""
        n, until = self.left.get(topic, (0, 0))
        return n if now_ns < until else 0

    def drain(self) -> int:
        """Deliver what was queued before this call (what the callbacks publish meanwhile
        waits for the next call: a lockstep chain never ends, and the executor needs its
        turns); return how many entries."""
        queue = self.queue
        n = len(queue)
        self.draining += 1
        try:
            for _ in range(n):
                fns, data, sent = queue.popleft()
                if fns is _DEFERRED:
                    sent.publish(data)
                    continue
                for fn in fns:
                    fn(data, sent)
        finally:
            self.draining -= 1
        return n

    def drain_until(self, end_ns: int) -> None:
        """Deliver, round after round (see :meth:`drain`), until nothing is queued or the
        monotonic clock reaches ``end_ns``."""
        clock = time.monotonic_ns
        while self.drain() and clock() < end_ns:
            pass

    def drain_all(self, limit: int = 100_000) -> None:
        """Deliver until nothing is queued (at the end of a run; ``limit`` rounds at most)."""
        for _ in range(limit):
            if not self.drain():
                return


def destroy_subscription(node, sub) -> None:
    """``node.destroy_subscription(sub)``, and the bus of the node's process told at once:
    it stops delivering to ``sub`` and counts it as gone while the middleware still matches
    it (``LEFT_GRACE_NS``). A node on the bus that drops a subscription while it runs (the
    reference's first measurement) drops it this way."""
    node.destroy_subscription(sub)
    for pub in node.__dict__.get('local_publishers', ()):
        if pub.bus is not None:
            pub.bus.rescan()
            return


class LocalPublisher:
    """A publisher of CDR bytes that goes through the process's :class:`LocalBus` while every
    reader its topic has is in the process (see the module docstring), and through rclpy's
    publisher otherwise. ``at_once`` (:data:`AHEAD` or :data:`IN_ORDER`): the readers of the
    process get the message inside :meth:`publish`, ahead of what the bus still holds (the
    controller's command: the answer a sample waits for, which would otherwise wait for the
    rest of the bus's round) or right after it (a sample); through the middleware it goes in
    turn like any other. ``get_subscription_count()``,
    ``topic_name`` and ``publisher`` (the rclpy publisher) are there for what looks at the
    graph."""

    def __init__(self, node, msg_type, topic: str, qos, at_once: str | None = None):
        self.publisher = node.create_publisher(msg_type, topic, qos)
        self.at_once = at_once
        self.topic_name = self.publisher.topic_name
        self.bus: LocalBus | None = None      # set by the spinner of the process
        self.via_dds = False                  # for good, once a reader outside was matched
        self.readers, self.generation, self.seen, self.countdown = None, -1, -1, 0
        node.__dict__.setdefault('local_publishers', []).append(self)

    def get_subscription_count(self) -> int:
        """The middleware publisher's matched readers."""
        return self.publisher.get_subscription_count()

    def publish(self, data: bytes) -> None:
        """Publish ``data`` (CDR bytes): to the process's own subscribers on the bus when it
        runs, and through the middleware to readers outside."""
        bus = self.bus
        if bus is None:
            self.publisher.publish(data)
            return
        if not self.via_dds and (self.countdown <= 0 or self.generation != bus.generation):
            self.check(bus)
        self.countdown -= 1
        if self.via_dds or not self.readers:
            if bus.queue:                   # in turn, behind what the bus still holds
                bus.queue.append((_DEFERRED, data, self.publisher))
            else:
                self.publisher.publish(data)
            return
        at_once = self.at_once
        if at_once is not None and (at_once == AHEAD or not bus.queue or not bus.draining):
            if at_once == IN_ORDER and bus.queue:
                bus.drain()                 # what was published before goes first
            sent = time.time_ns()
            bus.draining += 1               # a delivery under way, as in drain()
            try:
                for fn in self.readers:
                    fn(data, sent)
            finally:
                bus.draining -= 1
            return
        bus.queue.append((self.readers, data, time.time_ns()))

    def check(self, bus: LocalBus) -> None:
        """The matched readers looked at again: through the middleware for good once it
        matches a reader the bus does not know (and while the process has no reader of the
        topic, which the middleware serves as before). A subscription of the process that has
        just gone is one the bus knew (``LEFT_GRACE_NS``)."""
        self.countdown = RECOUNT
        matched = self.publisher.get_subscription_count()
        if matched != self.seen:            # a reader came or went: which, the bus looks
            self.seen = matched
            bus.rescan()
        self.generation = bus.generation
        self.readers = bus.readers.get(self.topic_name)
        self.via_dds = matched > (len(self.readers or ())
                                  + bus.leaving(self.topic_name, time.monotonic_ns()))
