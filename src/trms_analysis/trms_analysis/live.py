"""The live view: serialized messages forwarded to Foxglove over its WebSocket protocol.

A :class:`LiveView` runs a Foxglove WebSocket server (:mod:`.foxglove_ws`, which speaks both of
the protocol's subprotocol names) on ``host:port``, in a process of its own
(:mod:`.live_server`: the forwarding process's interpreter lock stays the loop's), and offers
one channel per topic,
with the topic's ``ros2msg`` schema and ``cdr`` messages, so that Foxglove decodes them as ROS
messages. Messages are forwarded untouched, as they were taken from the middleware, but at most
``rate_hz`` per topic (the latest one when it is time): a display needs tens of frames a
second, not the loop's thousand, and each forwarded message costs the process that forwards it.
The topics in ``every`` (``/diagnostics``: one message per node, each a different status, a
few a second; ``/trms/estop``) are forwarded whole.

No ROS import: the recorder (``trms run --live``) and the live node feed it what they take.
"""
from __future__ import annotations

from .bagwriter import typestore
from .live_server import ServerProcess


class LiveView:
    """A Foxglove WebSocket server forwarding serialized ROS messages, decimated per topic.

    Parameters
    ----------
    port : int
        TCP port (0: any free one; :attr:`port` says which).
    host : str
        Address to listen on: ``127.0.0.1`` keeps the view on this machine.
    rate_hz : float
        At most this many messages per second and topic; 0 forwards every message.
    """

    EVERY = ('/diagnostics', '/trms/estop')

    def __init__(self, port: int = 8765, host: str = '127.0.0.1', rate_hz: float = 30.0,
                 name: str = 'trms', every=EVERY):
        if rate_hz < 0:
            raise ValueError(f'rate_hz: expected >= 0, got {rate_hz}')
        self.server = ServerProcess(host, port, name)
        self.port = self.server.port
        self.period_ns = int(1e9 / rate_hz) if rate_hz > 0 else 0
        self.every = frozenset(every)
        self.channels = {}          # topic -> the server's channel id
        self._next_ns = {}          # topic -> the earliest time of the next forwarded message
        self.forwarded = 0

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Offer ``topic`` (``msgtype`` like ``sensor_msgs/msg/JointState``) to clients."""
        if topic in self.channels:
            return
        msgdef, _ = typestore().generate_msgdef(msgtype, ros_version=2)
        self.channels[topic] = self.server.add_channel(topic, 'cdr', msgtype, msgdef, 'ros2msg')
        self._next_ns[topic] = 0

    def offer(self, topic: str, time_ns: int, data: bytes) -> bool:
        """A message of ``topic`` received at ``time_ns``: forwarded if its topic's turn has
        come (True), else dropped."""
        due = self._next_ns.get(topic)
        if due is None or time_ns < due:
            return False
        if topic not in self.every:
            self._next_ns[topic] = time_ns + self.period_ns
        self.server.log(self.channels[topic], data, time_ns)
        self.forwarded += 1
        return True

    def offer_latest(self, rows) -> None:
        """``rows`` of (time_ns, topic, data) in time order: of each topic, the latest whose
        turn has come (a take's worth of messages at once, without a call per message)."""
        latest, every = {}, self.every
        for time_ns, topic, data in rows:
            if topic in every:
                self.offer(topic, time_ns, data)
            else:
                latest[topic] = (time_ns, data)
        for topic, (time_ns, data) in latest.items():
            self.offer(topic, time_ns, data)

    def url(self) -> str:
        """The address a Foxglove client connects to."""
        return f'ws://127.0.0.1:{self.port}'

    def close(self) -> None:
        """Stop the server (its clients are disconnected)."""
        self.server.close()
