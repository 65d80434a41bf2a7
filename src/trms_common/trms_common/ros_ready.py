"""Nodes that say what they read and write, so that a source finds its peers instead of counting
them (the ROS side of :func:`trms_common.gate.graph_missing`).

Every node a TRMS process runs (``run_node``, the container) gets an :class:`Announcer`: on
``/trms/ready`` (reliable, transient local, so a node that comes later hears it too) it says
its fully qualified name and each of its endpoints on the graph's topics with the peers it is
matched with (a ``diagnostic_msgs/DiagnosticStatus``: ``name`` the node, ``values`` one
``KeyValue`` per endpoint, key ``"writer /trms/measurement"``, value the matched count), again
whenever a count changes. A source with ``start_nodes`` (the plant, the bridge) opens its gate
once those nodes have announced and every link among them is matched from both ends, and then
announces ``started``; on hearing that, every announcer stops looking (nothing of it runs
during the loop).
"""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

READY_TOPIC = '/trms/ready'
# The middleware's own and this protocol's: not links a run waits for.
NOT_WAITED = frozenset({READY_TOPIC, '/rosout', '/parameter_events'})
READY_WRITER_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL,
                              history=HistoryPolicy.KEEP_LAST)
READY_READER_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL,
                              history=HistoryPolicy.KEEP_LAST)
POLL_S = 0.1
STARTED = 'started'


def endpoints(node) -> list:
    """``node``'s endpoints on the graph's topics: ``[(kind, topic, matched), ...]``, sorted;
    with those of the helper nodes it reads or writes through (``node.helper_nodes``: the
    recorder's raw taps), which are its own as far as its peers are concerned."""
    out = []
    for n in (node, *getattr(node, 'helper_nodes', ())):
        out += [('writer', p.topic_name, p.get_subscription_count()) for p in n.publishers
                if p.topic_name not in NOT_WAITED]
        out += [('reader', s.topic_name, s.get_publisher_count()) for s in n.subscriptions
                if s.topic_name not in NOT_WAITED]
    return sorted(out)


def to_status(name: str, eps, message: str = 'ready') -> DiagnosticStatus:
    """The announcement of node ``name`` with endpoints ``eps``."""
    return DiagnosticStatus(level=DiagnosticStatus.OK, name=name, message=message,
                            values=[KeyValue(key=f'{kind} {topic}', value=str(matched))
                                    for kind, topic, matched in eps])


def from_status(msg: DiagnosticStatus) -> list:
    """The endpoints an announcement lists."""
    out = []
    for kv in msg.values:
        kind, _, topic = kv.key.partition(' ')
        out.append((kind, topic, int(kv.value)))
    return out


class Announcer:
    """``node``'s announcements, and what the other nodes announced (:attr:`announced`: name
    -> endpoints; :attr:`started`: a source has started the run)."""

    def __init__(self, node):
        self.node = node
        self.name = node.get_fully_qualified_name()
        self.announced = {}
        self.started = False
        self._said = None
        self._pub = node.create_publisher(DiagnosticStatus, READY_TOPIC, READY_WRITER_QOS)
        self._sub = node.create_subscription(DiagnosticStatus, READY_TOPIC, self._heard,
                                             READY_READER_QOS)
        # A steady clock: on sim time the node's clock stands still until the run starts.
        self._timer = node.create_timer(POLL_S, self.poll,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.poll()

    def own(self) -> list:
        """This node's endpoints now."""
        return endpoints(self.node)

    def poll(self) -> None:
        """Announce the endpoints if they changed since the last announcement."""
        if self.started:
            return
        eps = self.own()
        if eps != self._said:
            self._said = eps
            self._pub.publish(to_status(self.name, eps))

    def start(self) -> None:
        """This node (a source) has started the run: say so, and stop looking."""
        self._pub.publish(to_status(self.name, self.own(), STARTED))
        self._stop()

    def _heard(self, msg: DiagnosticStatus) -> None:
        if msg.message == STARTED:
            self._stop()
        if msg.name != self.name:
            self.announced[msg.name] = from_status(msg)

    def _stop(self) -> None:
        self.started = True
        if self._timer is not None:
            self._timer.cancel()
            self.node.destroy_timer(self._timer)
            self._timer = None


def announce(node) -> Announcer:
    """``node``'s announcer (made once; a source makes its own earlier, for its gate)."""
    if getattr(node, 'announcer', None) is None:
        node.announcer = Announcer(node)
    return node.announcer
