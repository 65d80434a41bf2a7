"""Recorder node: every ``/trms`` topic, ``/diagnostics`` and ``/clock`` into a rosbag2/MCAP bag.

Subscriptions are raw (the serialized CDR bytes go to the file untouched; nothing is
deserialized) with a deep reliable history (a minute at 1 kHz), so a busy moment does not drop
messages. They are not dispatched one by one: every ``take_period`` (5 ms; in a realtime
container every millisecond, in the slack between a command and the next sample) the recorder
takes whatever each subscription holds and writes it in order of reception. A recorder woken per
message cost 0.36 of the two cores in a lockstep run (seven 1 kHz topics, a wake-up each);
taking in batches costs 0.21. The subscriptions live on a helper node of the same process,
``recorder_taps``, which no executor spins, so nothing dispatches them.

Times come from the middleware, not from the moment the recorder looks: the log time of a
message is its reception time and its publish time the sender's source timestamp (both system
clock, ns), as rosbag2 records them. With ``log_time: clock`` (lockstep runs), the log time is
instead the simulated time of the last ``/clock`` message received before it, as ``ros2 bag
record --use-sim-time`` records: the bag's timeline is then the run's, whatever the machine's
speed (the publish times keep the wall clock). The open chunk is flushed every
``flush_period`` seconds (0.5 by default: a killed recorder loses less than a second); a clean
stop (SIGINT, SIGTERM) takes what is left, then finalizes the MCAP file and ``metadata.yaml``.
Topics that appear later under ``/trms`` are picked up by a discovery timer.
"""
from __future__ import annotations

import errno
import importlib
import time
from collections import deque
from collections.abc import Callable
from operator import itemgetter
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from diagnostic_msgs.msg import DiagnosticArray

from trms_common.ros_diagnostics import ERROR, diagnostic_status
from trms_common.ros_messages import TOPICS, type_name
from trms_common.ros_ready import READY_TOPIC
from trms_common.ros_entry import node_main
from trms_common.ros_parameters import fixed_parameters
from trms_common.slack import in_slack, slack_task
from trms_common.config import ConfigError
from trms_common.parameters import Param

from .bagwriter import BagWriter, qos_profile
from .replay import clock_ns

# Each subscription's history: half a second at 1 kHz, a hundred take periods. A deeper one
# costs every publisher in the recorder's process: Fast DDS walks the reader's history on every
# delivery (60 000: a third of a realtime container's CPU; 1000: a quarter; 10: nothing seen).
QUEUE_DEPTH = 500
PARAMETERS = (
    Param('bag', '', 'bag directory to create (required; never overwritten)'),
    Param('flush_period', 0.5, 'time between forced chunk flushes', 's', low=0.05, high=1.0),
    Param('chunk_size', 65536, 'MCAP chunk size', 'bytes', low=1024, high=64 * 1024 * 1024),
    Param('compression', 'none', 'chunk compression of the MCAP file',
          choices=('none', 'zstd', 'lz4')),
    Param('max_bag_size', 0, 'a new file of the bag once one holds this many bytes (as '
          'ros2 bag record --max-bag-size; 0: no split)', 'bytes', low=0),
    Param('max_bag_duration', 0.0, 'a new file of the bag once one spans this long (as '
          'ros2 bag record --max-bag-duration; 0: no split)', 's', low=0.0),
    Param('take_period', 0.005, 'time between takes of the queued messages (in a realtime '
          'container: every 1 ms, in the slack after a command)', 's', low=0.001,
          high=0.1),
    Param('queue_depth', QUEUE_DEPTH, 'messages each subscription holds until taken', low=1),
    Param('discover', True, 'also record /trms topics that appear later'),
    Param('live_port', 0, 'serve what is recorded to Foxglove on this port (WebSocket); 0: '
          'no live view', low=0, high=65535),
    Param('live_host', '127.0.0.1', 'address the live view listens on (127.0.0.1: this '
          'machine only)'),
    Param('live_rate', 30.0, 'at most this many messages a second per topic to the live view',
          'Hz', low=1.0, high=1000.0),
    Param('log_time', 'reception', 'log times: the reception time (system clock), or clock: '
          'the simulated time of the last /clock received before (a lockstep run; as '
          'ros2 bag record --use-sim-time)', choices=('reception', 'clock')),
)


def parameter_table() -> tuple:
    """The node's parameters, one declaration each (``trms params recorder`` prints them)."""
    return PARAMETERS


# What ending a 64 KiB chunk takes here (0.1 ms median, 0.19 ms p99): not begun with less time
# than this; compressing it adds 0.1-0.2 ms (zstd, measured here: 0.11 ms median, 0.22 ms p99;
# lz4 half).
CHUNK_END_NS = 250_000
COMPRESS_NS = 300_000
CLOCK = '/clock'


def _not_dispatched(_msg) -> None:
    """The taps' callback: never called (the node is not spun; ``take`` reads the queues)."""


def offered(profile) -> dict:
    """A publisher's offered QoS (an rclpy ``QoSProfile``) in the bag's form."""
    def policy(p):
        return p.name.lower() if p.name != 'UNKNOWN' else 'unknown'
    return qos_profile(
        history=policy(profile.history), depth=profile.depth,
        reliability=policy(profile.reliability), durability=policy(profile.durability),
        deadline_ns=profile.deadline.nanoseconds, lifespan_ns=profile.lifespan.nanoseconds,
        liveliness=policy(profile.liveliness),
        lease_ns=profile.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


def message_class(type_name: str):
    """``sensor_msgs/msg/JointState`` -> the rclpy message class (ConfigError if absent)."""
    try:
        pkg, kind, name = type_name.split('/')
        return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except (ValueError, ImportError, AttributeError):
        raise ConfigError(f'message type {type_name} is not installed') from None


class RawTaps:
    """Raw subscriptions on a helper node of ``owner``'s process that no executor spins: they
    only queue, and :meth:`take` empties them (the recorder's and the live view's way of
    reading the graph without a wake-up per message). What a publisher of the same process
    hands over through the process's bus (``trms_common.node_bus``: :meth:`local_readers`)
    waits in a list of its own, taken with the rest."""

    def __init__(self, owner: Node, name: str, depth: int):
        self.qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                              history=HistoryPolicy.KEEP_LAST)
        self.node = rclpy.create_node(name, namespace='trms', context=owner.context,
                                      start_parameter_services=False, enable_rosout=False)
        # The owner announces the taps as its readers (trms_common.ros_ready): a source's
        # start gate waits until they are matched, so the bag misses no first sample.
        owner.helper_nodes = (*getattr(owner, 'helper_nodes', ()), self.node)
        self.subs = {}
        self.local = []         # from the bus: (received, sent, topic, data)

    def local_readers(self) -> list:
        """``(topic, fn(data, sent_ns))`` for the process's bus: one reader per tap, as in the
        middleware; the bus's time of delivery is the reception time."""
        append = self.local.append
        return [(sub.topic_name,
                 lambda data, sent, topic=topic: append((sent, sent, topic, data)))
                for topic, sub in self.subs.items()]

    def add(self, topic: str, cls) -> None:
        """Subscribe ``topic`` (message class ``cls``) for raw takes (never dispatched to a
        callback)."""
        sub = self.node.create_subscription(cls, topic, _not_dispatched, self.qos, raw=True)
        if not callable(getattr(sub.handle, 'take_message', None)):
            raise RuntimeError('rclpy: Subscription.handle.take_message, which the recorder '
                               'takes raw messages with, is gone; install the pinned rclpy '
                               '(constraints.txt) or update trms_analysis.recorder_node')
        self.subs[topic] = sub

    def type_of(self, topic: str) -> str:
        """The ROS type name of ``topic``'s messages."""
        return type_name(self.subs[topic].msg_type)

    def take(self) -> list:
        """Every queued message as (received, sent, topic, data), in order of reception."""
        got = self.local.copy()         # in the order of delivery already
        self.local.clear()
        local = len(got)
        for topic, sub in self.subs.items():
            # What rclpy's own wait_for_message calls: (bytes, message info) or None.
            take, cls = sub.handle.take_message, sub.msg_type
            while (item := take(cls, True)) is not None:
                data, info = item
                got.append((info['received_timestamp'], info['source_timestamp'], topic, data))
        if len(got) > local:
            got.sort(key=itemgetter(0))
        return got

    def discover(self, graph: Node, on_new) -> None:
        """Subscribe to the ``/trms`` topics that appeared since (``on_new(topic, type)``), but
        the start protocol's own (``/trms/ready``: said before the run, latched)."""
        for topic, types in graph.get_topic_names_and_types():
            if (topic in self.subs or not topic.startswith('/trms/') or len(types) != 1
                    or topic == READY_TOPIC):
                continue
            try:
                cls = message_class(types[0])
            except ConfigError:
                continue
            self.add(topic, cls)
            on_new(topic, types[0])

    def destroy(self) -> None:
        """Destroy the taps' node (its subscriptions with it)."""
        self.node.destroy_node()


DISCOVER_COST_S = 0.3e-3        # a look at the graph for new topics
SLACK_TAKE_PERIOD_S = 1e-3      # the take's period in a realtime process (in its slack)
TAKE_COST_S = 80e-6             # a take of 1 ms of a graph's messages (6): 35-46 us, p95 60-83
# What entering a topic into the bag takes here, its type prepared (the QoS its publishers offer,
# from the graph: 0.07-0.4 ms; the channel record with the QoS as YAML: 0.2-0.3 ms): a take
# does not begin it with less time than this left, but leaves it to the spinner's slack queue.
REGISTER_NS = 500_000


class RecorderNode(Node):
    """The recorder, as a node (``/trms/recorder``): every ``/trms`` topic, ``/diagnostics``
    and ``/clock`` (those there at the start and, with ``discover``, later) into a rosbag2/MCAP
    bag, finalized on stop. Parameters: :data:`PARAMETERS` (``bag``, ``log_time``,
    ``compression``, ``live_port``: the Foxglove view's, ...; ``trms params recorder``).
    """

    def __init__(self, node_name: str = 'recorder', *, namespace: str = 'trms', **kwargs):
        # composable: context, parameter_overrides, ... go to Node (trms_bringup.container)
        super().__init__(node_name, namespace=namespace, **kwargs)
        p = fixed_parameters(self, PARAMETERS)   # a change is refused with the reason
        if not p['bag']:
            raise ConfigError('bag: a bag directory is required')
        path = Path(p['bag'])
        if path.exists():
            raise ConfigError(f'bag: {path} exists; choose a new directory')
        self.writer = BagWriter(path, chunk_size=p['chunk_size'], chunk_ends='caller',
                                compression=p['compression'],
                                max_file_bytes=p['max_bag_size'],
                                max_file_ns=int(p['max_bag_duration'] * 1e9))
        self.failed = ''                # why recording stopped early (a write failed), if it did
        self.pub_diag = None
        self.sim_clock = p['log_time'] == 'clock'
        self.sim_ns = 0                 # the last /clock received (log_time: clock)
        self.chunk_end_ns = CHUNK_END_NS + (COMPRESS_NS if p['compression'] != 'none' else 0)
        self.flush_period = p['flush_period']
        take_period = p['take_period']
        self.activity = 0
        self.backlog = deque()          # taken, not yet written: (received, sent, topic, data)
        self.pending = set()            # work waiting in the slack queue (soon())
        self.taps = RawTaps(self, 'recorder_taps', p['queue_depth'])
        self.local_readers = self.taps.local_readers     # the taps, for the process's bus
        self.live = None
        if p['live_port'] > 0:          # trms run --live: what the recorder takes, to Foxglove
            from .live import LiveView
            self.live = LiveView(p['live_port'], p['live_host'], p['live_rate'])
            self.get_logger().info(f'live view on {self.live.url()} (Foxglove WebSocket)')
        for topic, cls in TOPICS.items():
            self.record(topic, cls)
        # Off the control path in a realtime container: between a command and the next sample.
        # In a realtime process, every millisecond, in a slack of TAKE_COST_S at least: a take
        # of 5 ms of a rig graph's messages (30, 0.12-0.27 ms to take from the queues alone)
        # did not fit the slack that the bridge leaves (0.13-0.4 ms), and the backlog grew for
        # the whole run.
        slack_task(self, take_period, self.take, cost_s=TAKE_COST_S,
                   slack_period_s=SLACK_TAKE_PERIOD_S)
        slack_task(self, self.flush_period, self.flush, cost_s=self.chunk_end_ns * 1e-9)
        if p['discover']:
            slack_task(self, 1.0, self.discover, cost_s=DISCOVER_COST_S)
        self.get_logger().info(f'recording {len(self.taps.subs)} topics to {path}')

    # run_node: on SIGINT/SIGTERM keep taking queued messages until idle, then close().
    DRAIN_ON_STOP = True

    def record(self, topic: str, cls) -> None:
        """Subscribe to ``topic``; it enters the bag with its first message, when its
        publishers (and so the QoS they offer, which the bag keeps) are known. Its type's
        definition is worked out now, before the run."""
        self.taps.add(topic, cls)
        self.subscribed(topic, self.taps.type_of(topic))

    def subscribed(self, topic: str, msgtype: str) -> None:
        """A tap on ``topic`` is there (from the start, or discovered): its type prepared for
        the bag, and the topic offered to the live view."""
        self.writer.prepare(msgtype)
        if self.live is not None:
            self.live.add_topic(topic, msgtype)

    def register(self, topic: str) -> None:
        """``topic`` into the bag, with the QoS each of its publishers offers (as rosbag2)."""
        offers = [offered(info.qos_profile)
                  for info in self.get_publishers_info_by_topic(topic)]
        self.writer.add_topic(topic, self.taps.type_of(topic), offers)

    def take(self, deadline_ns: int | None = None) -> None:
        """Take every queued message, in order of reception across topics, and write what
        time allows: all of it, or (``deadline_ns``, monotonic, given by the spinner of a
        realtime process) until then; the rest waits for the next take."""
        got = self.taps.take()
        if self.failed:                 # stopped: the queues are emptied, nothing written
            return
        if got and self.live is not None:
            self.live.offer_latest((r, topic, data) for r, _, topic, data in got)
        if self.sim_clock:
            got = self.on_sim_clock(got)
        self.backlog.extend(got)
        self.activity += len(got)
        self.guarded(self.write_backlog, deadline_ns)

    def guarded(self, work: Callable, *args) -> None:
        """``work(*args)``, a write to the bag: a write that fails (the disk full, a file-size
        limit, the disk gone) stops the recording (:meth:`stop_recording`) instead of the
        node, whose process may be the control loop's."""
        if self.failed:
            return
        try:
            work(*args)
        except OSError as exc:
            self.stop_recording(exc)

    def stop_recording(self, exc: OSError) -> None:
        """The bag ended where its last complete chunk ends (:meth:`BagWriter.abandon`), the
        error on the console and in ``/diagnostics`` (level ERROR, every second from now on),
        every message still taken dropped."""
        code = errno.errorcode.get(exc.errno, '') if exc.errno else ''
        self.failed = (f'{exc.strerror or exc}{f" ({code})" if code else ""}'
                       f'{f" writing {exc.filename}" if exc.filename else ""}')
        left = self.writer.abandon(self.failed)
        self.backlog.clear()
        w = self.writer
        kept = (f'{w.message_count} messages up to t = {(w.end_ns - w.start_ns) * 1e-9:.1f} s'
                if w.start_ns is not None else 'no message')
        self.get_logger().error(f'recording stopped: {self.failed}; the bag {w.path} keeps '
                                f'{kept}' + ''.join(f'; {x}' for x in left))
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.publish_failure()
        self.create_timer(1.0, self.publish_failure)

    def publish_failure(self) -> None:
        """``/diagnostics``: the recording stopped, and why."""
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        w = self.writer
        msg.status.append(diagnostic_status(
            f'{self.get_namespace().rstrip("/")}/{self.get_name()}', 'bag', ERROR,
            f'recording stopped: {self.failed}',
            {'bag': str(w.path), 'messages_kept': w.message_count,
             'files': ', '.join(f['path'] for f in w.files)}))
        self.pub_diag.publish(msg)

    def soon(self, key, work: Callable[[], None], cost_ns: int) -> None:
        """``work`` in the spinner's slack queue, once until it has run (``key`` names it)."""
        if key in self.pending:
            return
        self.pending.add(key)

        def run():
            self.pending.discard(key)
            work()
        in_slack(self, run, cost_ns * 1e-9)

    def enter_soon(self) -> None:
        """Every topic of the backlog not yet in the bag, entered from the slack queue (all of
        them at once: one after the other, each would wait for its own long slack)."""
        for topic in {item[2] for item in self.backlog}.difference(self.writer.topics):
            self.soon(('enter', topic), lambda topic=topic: self.enter(topic), REGISTER_NS)

    def enter(self, topic: str) -> None:
        """Register ``topic`` in the bag if a take has not already."""
        if topic not in self.writer.topics:         # a take may have entered it meanwhile
            self.guarded(self.register, topic)

    def end_chunk_soon(self) -> None:
        """End the full chunk in the next slack (not on the control path)."""
        self.soon('end chunk', self.end_chunk, self.chunk_end_ns)

    def end_chunk(self) -> None:
        """Write the chunk out if it is still full."""
        if self.writer.chunk_full:                  # a take may have ended it meanwhile
            self.guarded(self.writer.end_chunk)

    def on_sim_clock(self, got: list) -> list:
        """``got`` (in reception order) with each log time replaced by the simulated time of
        the last /clock received before it (0 before the first)."""
        out, now = [], self.sim_ns
        for received, sent, topic, data in got:
            if topic == CLOCK:
                now = clock_ns(data)
            out.append((now, sent, topic, data))
        self.sim_ns = now
        return out

    def write_backlog(self, deadline_ns: int | None = None) -> None:
        """The backlog to the bag, in order, until ``deadline_ns``. A topic's first message
        enters its topic (:meth:`register`) first, and a full chunk is ended, where the time
        left allows it (REGISTER_NS, ``chunk_end_ns``); if not, the topic's entry waits for
        :meth:`enter_soon` (and the backlog behind its first message with it), the chunk's end for
        :meth:`end_chunk_soon`, both in the spinner's slack queue, while messages go on into the
        open chunk. A realtime process's slack after a reply can stay shorter than either
        (the rig path's: 0.25-0.3 ms at a take), and the spinner runs them in the slack with
        the most time, 0.1 s later at most: the backlog does not wait for a slack that never
        comes."""
        backlog, writer, write = self.backlog, self.writer, self.writer.write
        clock, end_ns, known = time.monotonic_ns, self.chunk_end_ns, writer.topics
        while backlog:
            topic = backlog[0][2]
            new, full = topic not in known, writer.chunk_full
            if deadline_ns is not None:
                left = deadline_ns - clock()
                if left <= 0:
                    break
                if new and left < REGISTER_NS:
                    if ('enter', topic) not in self.pending:
                        self.enter_soon()
                    break
                if full and left < end_ns:
                    self.end_chunk_soon()
                    full = False
            if new:
                self.register(topic)
            if full:
                writer.end_chunk()
            received, sent, topic, data = backlog.popleft()
            write(topic, received, data, sent)
        if writer.chunk_full:
            if deadline_ns is None or deadline_ns - clock() >= end_ns:
                writer.end_chunk()
            else:
                self.end_chunk_soon()

    def flush(self, deadline_ns: int | None = None) -> None:
        """Every ``flush_period``: the open chunk to the file (a slack task that waits for the
        time it takes, 0.1 s at most)."""
        self.guarded(self.writer.flush)

    def discover(self, deadline_ns=None) -> None:
        """Subscribe the /trms topics that appeared since the start (``discover``)."""
        def appeared(topic, msgtype):
            self.subscribed(topic, msgtype)
            self.get_logger().info(f'recording {topic} ({msgtype}) as it appeared')
        self.taps.discover(self, appeared)

    def close(self) -> None:
        """Take what is still queued, enter the topics that had no message, and finalize the bag
        (its metadata with the counts)."""
        t0 = time.monotonic()
        try:
            self.take()                 # what is still queued, and the backlog
            for topic in self.taps.subs:    # a topic without messages is in the bag too
                if topic not in self.writer.topics:
                    self.guarded(self.register, topic)
            self.taps.destroy()
        except Exception as exc:        # the context gone under us (an external shutdown)
            self.get_logger().warn(f'could not take the last messages: {exc}')
        finally:
            self.guarded(self.writer.close)     # the bag is finalized whatever happened
            if self.live is not None:
                self.live.close()
        if not self.failed:             # a stopped recording said what it kept when it stopped
            self.get_logger().info(f'closed {self.writer.path}: {self.writer.message_count} '
                                   f'messages ({time.monotonic() - t0:.2f} s to finalize)')


main = node_main('recorder_node', RecorderNode)


if __name__ == '__main__':
    raise SystemExit(main())
