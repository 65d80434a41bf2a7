"""Reference node: publishes ``/trms/reference`` from a reference spec (see reference.py).

``trigger: clock`` (lockstep): one reference per ``/clock`` message, stamped ``lead`` periods
after that time (the references of the first ``lead`` samples come with the first clock), so
every sample the plant takes has its reference, and it is already at the controller when the
sample arrives: the reference is a function of time, and running ahead takes one hop off the
lockstep critical path. Scenario time is the clock. ``trigger:
measurement`` (realtime): one reference per ``/trms/measurement``, stamped like it; scenario
time counts from the first measurement, so a realtime run starts its references with the plant.
``trigger: timer`` (realtime): a timer at ``rate_hz`` stamped with the node's clock; scenario
time counts from the first measurement, after which the node stops listening to the
measurements (each subscriber of a 1 kHz topic costs the plant a delivery per sample; the
controller takes the newest reference in realtime anyway); nothing is published before it.
With ``duration``, the node is done (and exits) once the scenario's last sample has its
reference. With ``start_subscribers``, the node listens to its trigger only once that many
readers of ``/trms/reference`` are matched, so the plant's start gate also covers the
reference's path.
The spec is the scenario's ``reference:`` block as a YAML string; a bad spec at start-up is a
one-line error and exit code 2.
"""
from __future__ import annotations

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from trms_common.ros_messages import clock_reader, measurement_reader, stamp_to_ns
from trms_common.ros_entry import node_main
from trms_common.ros_gate import subscribe_when_matched
from trms_common.ros_qos import READER_QOS, SENSOR_QOS
from trms_common.ros_parameters import fixed_parameters
from trms_common.slack import slack_task
from trms_common.parameters import RT_PROCESS_PRIORITY, Param
from trms_common.node_bus import LocalPublisher, destroy_subscription

from .ros_control_messages import ReferenceWriter
from .reference import Reference

PARAMETERS = (
    Param('reference', '', 'the reference, a mapping {pitch: [components], yaw: [components]} '
          '(docs/control.md)', yaml=True),
    Param('rate_hz', 1000.0, 'loop rate; the second point is one period ahead', 'Hz', low=1.0,
          high=20000.0),
    Param('trigger', 'clock', 'what each point answers: the clock (lockstep), a measurement '
          '(realtime) or its own timer', choices=('clock', 'measurement', 'timer')),
    Param('lead', 1, 'trigger clock: publish this many periods ahead of the clock', low=0),
    Param('start_subscribers', 0, 'reference readers to wait for before listening to the '
          'trigger', low=0),
    Param('duration', 0.0, 'scenario time after which the node is done and exits; 0: never',
          's', low=0.0),
    RT_PROCESS_PRIORITY,
)


def parameter_table() -> tuple:
    """The node's parameters, one declaration each (``trms params reference`` prints them)."""
    return PARAMETERS


class ReferenceNode(Node):
    """The reference generators, as a node (``/trms/reference``).

    Publishes ``/trms/reference`` (y_d and its derivatives now and one period later, per axis);
    triggered by ``/clock`` (lockstep, ``trigger: clock``) or by its own timer from the first
    ``/trms/measurement`` (realtime, ``trigger: timer``). Parameters: ``reference`` (the
    scenario's block as YAML text), ``rate_hz``, ``duration``, ``trigger``,
    ``start_subscribers`` (``trms params reference`` lists them).
    """
    def __init__(self, node_name: str = 'reference', *, namespace: str = 'trms', **kwargs):
        # composable: context, parameter_overrides, ... go to Node (trms_bringup.container)
        super().__init__(node_name, namespace=namespace, **kwargs)
        p = fixed_parameters(self, PARAMETERS)   # a change is refused with the reason
        self.core = Reference(PARAMETERS[0].to_config(p['reference']) or {})
        rate = p['rate_hz']
        self.period_ns = int(round(1e9 / rate))
        self.writer = ReferenceWriter(self.period_ns)
        self.pub = LocalPublisher(self, JointTrajectory, 'reference', SENSOR_QOS)
        self.origin_ns = None           # scenario time 0 (None: the clock's own zero)
        self.duration_ns = int(round(p['duration'] * 1e9))
        self.done = False if self.duration_ns else None     # None: no end of its own
        self.lead = p['lead']
        self.clocks = 0
        self.rt_process_priority = p['rt_process_priority']
        trigger = p['trigger']
        self.end_margin_ns = self.period_ns    # the last sample is at duration - period
        if trigger == 'clock':
            self.origin_ns = 0
            self.end_margin_ns = self.period_ns * (1 - self.lead)

            def listen():
                clock_reader().subscribe(self, '/clock', self.on_clock, READER_QOS)
        elif trigger == 'measurement':
            def listen():
                measurement_reader().subscribe(self, 'measurement', self.on_measurement,
                                               READER_QOS)
        else:                           # timer
            self.first = None
            self.timer_period = 1.0 / rate

            def listen():
                self.first = measurement_reader().subscribe(self, 'measurement',
                                                            self.on_first, READER_QOS)
        subscribe_when_matched(self, self.pub, p['start_subscribers'], listen)
        self.count = 0
        self.get_logger().info(
            f'reference at {rate:g} Hz on its {trigger}'
            + (f', for {self.duration_ns * 1e-9:g} s' if self.duration_ns else ', until stopped'))

    def publish_at(self, stamp_ns: int) -> None:
        """Publish the reference for the sample at ``stamp_ns`` (now and one period later), and
        say when the scenario's length is reached."""
        if self.origin_ns is None:
            self.origin_ns = stamp_ns
        rel = stamp_ns - self.origin_ns
        now = self.core.sample(rel * 1e-9)
        nxt = self.core.sample((rel + self.period_ns) * 1e-9)
        self.pub.publish(self.writer.fill(stamp_ns, now, nxt))
        self.count += 1
        # Done once the last sample of the scenario has its reference (on the clock, the
        # reference of the last clock too: ``lead`` periods past it).
        if self.duration_ns and rel >= self.duration_ns - self.end_margin_ns:
            if self.done is False:
                self.get_logger().info(f'done: {self.count} references, the last at '
                                       f't = {rel * 1e-9:.3f} s')
            self.done = True

    def on_clock(self, msg: Clock) -> None:
        """Lockstep: a /clock tick; the references ``lead`` periods ahead of it."""
        stamp = stamp_to_ns(msg.clock)
        first = 0 if self.clocks == 0 else self.lead
        self.clocks += 1
        for j in range(first, self.lead + 1):
            self.publish_at(stamp + j * self.period_ns)

    def on_measurement(self, msg: JointState) -> None:
        """A measurement: the reference for its stamp."""
        self.publish_at(stamp_to_ns(msg.header.stamp))

    def on_first(self, msg: JointState) -> None:
        """Realtime: the first measurement starts the reference's time and its own timer."""
        if self.first is None:
            return
        destroy_subscription(self, self.first)
        self.first = None
        self.origin_ns = stamp_to_ns(msg.header.stamp)
        self.publish_at(self.origin_ns)
        slack_task(self, self.timer_period, self.on_timer)

    def on_timer(self, deadline_ns: int | None = None) -> None:
        """Realtime: the reference for the clock's now."""
        self.publish_at(self.get_clock().now().nanoseconds)


main = node_main('reference_node', ReferenceNode)


if __name__ == '__main__':
    raise SystemExit(main())
