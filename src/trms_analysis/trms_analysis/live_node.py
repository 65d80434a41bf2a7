"""Live node: the running graph served to Foxglove (WebSocket, ``ros2msg`` schemas, CDR).

Every ``/trms`` topic and ``/diagnostics`` is taken raw, as the recorder takes it (subscriptions
on a helper node that nothing spins, emptied every ``1 / rate`` seconds), and the latest
message of each topic is forwarded to the clients of a Foxglove WebSocket server on
``host:port`` (:class:`trms_analysis.live.LiveView`). Open it in Foxglove with "Open
connection", Foxglove WebSocket, ``ws://localhost:8765``, and the layout
``config/foxglove/trms.json``.

``trms run --live`` does not start this node: there the recorder, which takes every message
anyway, forwards them, so the live view costs the 1 kHz publishers no extra delivery. This node
is the live view for a graph started otherwise (``ros2 run``, ``ros2 launch``), and each of
its subscriptions costs the publishers one delivery per message.
"""
from __future__ import annotations

from rclpy.node import Node

from trms_common.ros_messages import TOPICS
from trms_common.ros_entry import node_main
from trms_common.ros_parameters import fixed_parameters
from trms_common.parameters import Param

from .live import LiveView
from .recorder_node import RawTaps

PARAMETERS = (
    Param('port', 8765, 'TCP port of the Foxglove WebSocket server', low=1, high=65535),
    Param('host', '127.0.0.1', 'address to listen on (127.0.0.1: this machine only)'),
    Param('rate', 30.0, 'messages a second per topic to the clients (the latest of each)', 'Hz',
          low=1.0, high=200.0),
    Param('queue_depth', 100, 'messages each subscription holds until taken', low=1),
)


def parameter_table() -> tuple:
    """The node's parameters (:data:`PARAMETERS`)."""
    return PARAMETERS


class LiveNode(Node):
    """The live view for a graph started otherwise (``ros2 run``, ``ros2 launch``), as a node:
    subscribes the ``/trms`` topics and ``/diagnostics`` and serves them to Foxglove on
    ``port``. Parameters: :data:`PARAMETERS`.
    """
    def __init__(self, node_name: str = 'live', *, namespace: str = 'trms', **kwargs):
        super().__init__(node_name, namespace=namespace, **kwargs)
        p = fixed_parameters(self, PARAMETERS)   # a change is refused with the reason
        self.view = LiveView(p['port'], p['host'], p['rate'])
        self.taps = RawTaps(self, 'live_taps', p['queue_depth'])
        self.local_readers = self.taps.local_readers     # the taps, for the process's bus
        for topic, cls in TOPICS.items():
            self.taps.add(topic, cls)
            self.view.add_topic(topic, self.taps.type_of(topic))
        self.create_timer(1.0 / p['rate'], self.forward)
        self.create_timer(1.0, lambda: self.taps.discover(self, self.view.add_topic))
        self.get_logger().info(f'live view on {self.view.url()} (Foxglove WebSocket)')

    def forward(self) -> None:
        """Offer the newest message of each topic to the connected clients."""
        self.view.offer_latest((r, topic, data) for r, _, topic, data in self.taps.take())

    def close(self) -> None:
        """Destroy the taps and stop the view."""
        self.taps.destroy()
        self.view.close()


main = node_main('live_node', LiveNode)


if __name__ == '__main__':
    raise SystemExit(main())
