"""Replay node: publishes a recorded bag back, at the recorded pace times ``rate``, with /clock.

The serialized messages go out untouched (raw publishing), on publishers of the recorded types
with the graph's QoS, so the estimator or the controller can be re-run on recorded data: start
them (and a recorder) first, list their subscriptions in ``wait_for``, and the replay begins
once they are all connected. The node exits when the last message is out (exit code 0), or with
code 3 when ``wait_for`` is not met within ``start_timeout``.
"""
from __future__ import annotations

import time

from rclpy.node import Node

from trms_common.ros_entry import node_main
from trms_common.gate import missing_peers, StartGate
from trms_common.ros_qos import SENSOR_QOS
from trms_common.ros_parameters import fixed_parameters
from trms_common.config import ConfigError
from trms_common.parameters import START_DELAY_S, Param
from trms_common.node_bus import LocalPublisher

from .bag import BagError, read_bag
from .recorder_node import message_class
from .replay import Playlist

PARAMETERS = (
    Param('bag', '', 'bag directory (or .mcap file) to replay (required)'),
    Param('rate', 1.0, 'replay speed: 1 = recorded pace, 2 = twice as fast', low=1e-3,
          high=1000.0),
    Param('topics', '', 'topics to replay, comma separated (empty: every recorded topic)'),
    Param('clock', 'bag', 'bag: replay the recorded /clock, or make one from the measurement '
          'stamps; none: no /clock', choices=('bag', 'none')),
    Param('wait_for', '', 'start gate, comma separated topic:subscribers pairs'),
    Param('start_delay', START_DELAY_S, 'wait after the gate opens (discovery settles)', 's',
          low=0.0),
    Param('start_timeout', 30.0, 'wait for the gate this long, then give up (exit code 3)',
          's', low=0.0),
)


def parameter_table() -> tuple:
    """The node's parameters, one declaration each (``trms params replay`` prints them)."""
    return PARAMETERS


TICK_S = 0.001


def parse_gate(text) -> dict:
    """``'/trms/measurement:2, /trms/applied_command:2'`` -> {topic: count}."""
    items = text if isinstance(text, (list, tuple)) else str(text).split(',')
    gate = {}
    for item in (i.strip() for i in items):
        if not item:
            continue
        topic, _, count = item.rpartition(':')
        if not topic or not count.isdigit():
            raise ConfigError(f'wait_for: expected topic:count, got {item!r}')
        gate[topic] = int(count)
    return gate


class ReplayNode(Node):
    """A bag published back, as a node (``/trms/replay``): each recorded topic at the recorded
    pace times ``rate``, with ``/clock`` (``clock``). Parameters: :data:`PARAMETERS` (``bag``,
    ``rate``, ``topics``, the start gate ``wait_for``; ``trms params replay``).
    """
    def __init__(self, node_name: str = 'replay', *, namespace: str = 'trms', **kwargs):
        # composable: context, parameter_overrides, ... go to Node (trms_bringup.container)
        super().__init__(node_name, namespace=namespace, **kwargs)
        p = fixed_parameters(self, PARAMETERS)   # a change is refused with the reason
        if not p['bag']:
            raise ConfigError('bag: a bag to replay is required')
        self.rate = p['rate']
        topics = p['topics']
        if isinstance(topics, str):
            topics = [t.strip() for t in topics.split(',') if t.strip()]
        try:
            self.playlist = Playlist.from_bag(read_bag(p['bag']), topics or None,
                                              clock=p['clock'])
        except (BagError, ValueError) as exc:
            raise ConfigError(str(exc)) from None
        self.gate = parse_gate(p['wait_for'])
        self.start_timeout = p['start_timeout']
        self.pubs = {}
        for topic, type_name in self.playlist.types.items():
            qos = 10 if topic == '/diagnostics' else SENSOR_QOS
            self.pubs[topic] = LocalPublisher(self, message_class(type_name), topic, qos)
        unknown = set(self.gate) - set(self.pubs)
        if unknown:
            raise ConfigError(f'wait_for: {", ".join(sorted(unknown))} is not replayed')
        self.start = StartGate(self.gate_missing, p['start_delay'], self.start_timeout,
                               log=self.get_logger().info if self.gate else None)
        self.t0 = None
        self.next = 0
        self.published = 0
        self.done = False
        self.exit_code = 0
        self.create_timer(TICK_S, self.tick)
        self.get_logger().info(f'{len(self.playlist)} messages on {len(self.pubs)} topics, '
                               f'{self.playlist.duration_s:.1f} s at rate {self.rate:g}')

    def gate_missing(self) -> list:
        """The readers the start gate still waits for, as words."""
        return missing_peers((f'{t} readers', self.pubs[t].get_subscription_count(), n)
                             for t, n in self.gate.items())

    def tick(self) -> None:
        """Publish every message that is due at the replay's pace (and /clock), and end after
        the last."""
        if self.done:
            return
        now = time.monotonic()
        if self.t0 is None:
            state = self.start.poll(now)
            if state == 'timeout':
                self.get_logger().error(f'wait_for not met within {self.start_timeout:g} s')
                self.exit_code, self.done = 3, True
            if state != 'open':
                return
            self.t0 = now
        pl = self.playlist
        end = pl.due(self.next, (now - self.t0) * 1e9, self.rate)
        for i in range(self.next, end):
            self.pubs[pl.topics[i]].publish(pl.payloads[i])
        self.published += end - self.next
        self.next = end
        if self.next >= len(pl):
            self.done = True
            self.get_logger().info(f'replayed {self.published} messages in '
                                   f'{now - self.t0:.2f} s')


main = node_main('replay_node', ReplayNode)


if __name__ == '__main__':
    raise SystemExit(main())
