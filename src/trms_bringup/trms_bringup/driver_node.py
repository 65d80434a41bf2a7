"""Nodes that live in the launcher's process: an observer, and a lockstep command source.

:class:`Observer` records what the graph publishes (measurements, applied commands, true
states, commands, plant diagnostics) for the launcher's summary and for the graph tests.
:class:`LockstepDriver` also answers every measurement through a plain policy
``policy(k, t, y) -> (u1, u2)``: the command source of open-loop plant scenarios.
"""
from __future__ import annotations

from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState

from trajectory_msgs.msg import JointTrajectory

from trms_common.layout import reference_from_msg
from trms_common import ros_messages
from trms_common.ros_qos import MONITOR_QOS, SENSOR_QOS
from trms_control.ros_control_messages import reference_reader


class Observer(Node):
    """Records the graph's topics; ``done`` once ``samples`` measurements were seen.

    ``topics``: which of :data:`TOPICS` to read (default: all); the diagnostics are always
    read. Read no more than is needed: every extra subscriber of a 1 kHz topic costs its
    publisher one more delivery per sample, and a reader in a process of its own keeps up with a
    lockstep graph faster than real time only while it reads little (a writer keeps 1000
    samples for it). ``topics=()``: only the diagnostics (progress from the plant's step
    count), for runs whose data comes from the recorder's bag.
    """

    TOPICS = ('measurement', 'applied_command', 'state/truth', 'state/estimate', 'command',
              'reference')

    def __init__(self, samples: int, *, context=None, name='observer',
                 topics: tuple | None = None):
        super().__init__(name, namespace='trms', context=context)
        self.samples = samples
        self.measurements = []      # (stamp_ns, psi, phi)
        self.applied = []           # (stamp_ns, u1, u2)
        self.truth = []             # (stamp_ns, x0..x6)
        self.commands = []          # (stamp_ns, u1, u2)
        self.references = []        # (stamp_ns, psi_d, phi_d)
        self.estimates = []         # (stamp_ns, x0..x6)
        self.diagnostics = {}       # status name -> list of DiagnosticStatus
        q = MONITOR_QOS
        self.create_subscription(DiagnosticArray, '/diagnostics', self.on_diag, 10)
        # Raw subscriptions read through the topics' skeletons (trms_common.ros_messages): an
        # observer that deserialized every message of six 1 kHz topics fell behind a lockstep
        # graph by more than the writers' history, and lost samples.
        readers = {'measurement': (ros_messages.measurement_reader(), self.on_measurement),
                   'applied_command': (ros_messages.command_reader(), self.on_applied),
                   'state/truth': (ros_messages.state_reader(), self.on_truth),
                   'state/estimate': (ros_messages.state_reader(), self.on_estimate),
                   'command': (ros_messages.command_reader(), self.on_command),
                   'reference': (reference_reader(1_000_000), self.on_reference)}
        unknown = set(topics or ()) - set(readers)
        if unknown:
            raise ValueError(f'Observer: no reader for {", ".join(sorted(unknown))}')
        for topic in self.TOPICS if topics is None else topics:
            reader, callback = readers[topic]
            reader.subscribe(self, topic, callback, q)

    @property
    def done(self) -> bool:
        """Whether every sample of the run has been seen."""
        return len(self.measurements) >= self.samples

    @property
    def samples_seen(self) -> int:
        """Measurements seen here, or (``topics=()``) the steps the plant last reported."""
        if self.measurements:
            return len(self.measurements)
        st = self.last_diagnostics('trms/plant')
        vals = {kv.key: kv.value for kv in st.values} if st is not None else {}
        return int(vals.get('steps', 0))

    def on_measurement(self, msg: JointState) -> None:
        """Keep a measurement (stamp, pitch, yaw)."""
        stamp = ros_messages.stamp_to_ns(msg.header.stamp)
        self.measurements.append((stamp,) + tuple(ros_messages.angles(msg)))

    def on_applied(self, msg: JointState) -> None:
        """Keep an applied voltage (stamp, u1, u2)."""
        stamp = ros_messages.stamp_to_ns(msg.header.stamp)
        self.applied.append((stamp,) + tuple(ros_messages.efforts(msg)))

    def on_truth(self, msg: JointState) -> None:
        """Keep a true state (stamp and the seven states)."""
        stamp = ros_messages.stamp_to_ns(msg.header.stamp)
        self.truth.append((stamp,) + ros_messages.state_from_msg(msg))

    def on_estimate(self, msg: JointState) -> None:
        """Keep an estimate (stamp and the seven states)."""
        stamp = ros_messages.stamp_to_ns(msg.header.stamp)
        self.estimates.append((stamp,) + ros_messages.state_from_msg(msg))

    def on_command(self, msg: JointState) -> None:
        """Keep a command (stamp, u1, u2)."""
        stamp = ros_messages.stamp_to_ns(msg.header.stamp)
        self.commands.append((stamp,) + tuple(ros_messages.efforts(msg)))

    def on_reference(self, msg: JointTrajectory) -> None:
        """Keep a reference's angles (stamp, pitch, yaw)."""
        stamp, now, _, _ = reference_from_msg(msg)
        self.references.append((stamp, now[0][0], now[1][0]))

    def run_data(self, info=None):
        """What was seen, as a :class:`~trms_analysis.rundata.RunData` aligned on the
        measurements."""
        from trms_analysis.rundata import RunData
        return RunData.from_records(self.measurements, self.references, self.commands,
                                    self.applied, self.truth, info, self.estimates)

    def on_diag(self, msg: DiagnosticArray) -> None:
        """Keep each status of a diagnostics message, by name."""
        for s in msg.status:
            self.diagnostics.setdefault(s.name, []).append(s)

    def last_diagnostics(self, name: str = 'trms/plant'):
        """The last status named ``name`` (None before any)."""
        got = self.diagnostics.get(name)
        return got[-1] if got else None


class LockstepDriver(Observer):
    """Publishes ``/trms/command`` stamped like each ``/trms/measurement`` it answers (in
    realtime too: it is a command source that answers every sample). A policy returning None
    leaves the sample unanswered (a controller gone silent)."""

    def __init__(self, policy: Callable, samples: int, *, context=None, name='driver'):
        super().__init__(samples, context=context, name=name,
                         topics=tuple(t for t in self.TOPICS if t != 'command'))
        self.policy = policy
        self.pub = self.create_publisher(JointState, 'command', SENSOR_QOS)
        self.writer = ros_messages.command_writer()

    def on_measurement(self, msg: JointState) -> None:
        """A measurement: kept, and answered with the policy's voltages stamped with it
        (lockstep: the plant waits for them)."""
        k = len(self.measurements)
        super().on_measurement(msg)
        if k >= self.samples:
            return
        stamp, psi, phi = self.measurements[-1]
        u = self.policy(k, stamp * 1e-9, (psi, phi))
        if u is None:
            return
        self.commands.append((stamp, u[0], u[1]))
        self.pub.publish(self.writer.fill(stamp, u))


class Counter(Node):
    """Counts the messages on ``topic`` (raw: nothing is deserialized)."""

    def __init__(self, topic: str, msg_type, *, context=None, name='counter'):
        super().__init__(name, namespace='trms', context=context)
        self.count = 0
        self.sub = self.create_subscription(msg_type, topic, self.on_message, MONITOR_QOS,
                                            raw=True)

    def on_message(self, data) -> None:
        """Count one message."""
        self.count += 1
