"""A command source for lockstep runs: answers every measurement through a policy and records.

Used by ``trms run`` for open-loop plant scenarios and by the graph tests as the far end of the
plant node. The policy is a plain callable ``policy(k, t, y) -> (u1, u2)``; the node only
converts, calls and publishes, and keeps what it saw for the caller.
"""
from __future__ import annotations

from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState

from trms_plant import conversions as cv
from trms_plant.plant_node import SENSOR_QOS


class LockstepDriver(Node):
    """Publishes ``/trms/command`` stamped like each ``/trms/measurement`` it answers.

    Parameters
    ----------
    policy : callable
        ``policy(k, t, y) -> (u1, u2)`` with k the sample count, t the stamp (s), y the angles.
    samples : int
        Number of measurements to answer; ``done`` becomes true after the last one.
    """

    def __init__(self, policy: Callable, samples: int, *, context=None, name='driver'):
        super().__init__(name, namespace='trms', context=context)
        self.policy = policy
        self.samples = samples
        self.measurements = []      # (stamp_ns, psi, phi)
        self.applied = []           # (stamp_ns, u1, u2)
        self.truth = []             # (stamp_ns, x0..x6)
        self.commands = []          # (stamp_ns, u1, u2)
        self.diagnostics = []       # DiagnosticStatus of the plant, as received
        self.pub = self.create_publisher(JointState, 'command', SENSOR_QOS)
        self.create_subscription(JointState, 'measurement', self.on_measurement, SENSOR_QOS)
        self.create_subscription(JointState, 'applied_command', self.on_applied, SENSOR_QOS)
        self.create_subscription(JointState, 'state/truth', self.on_truth, SENSOR_QOS)
        self.create_subscription(DiagnosticArray, '/diagnostics', self.on_diag, 10)
        self.writer = cv.command_writer()

    @property
    def done(self) -> bool:
        return len(self.measurements) >= self.samples

    def on_measurement(self, msg: JointState) -> None:
        stamp = cv.stamp_to_ns(msg.header.stamp)
        y = cv.angles(msg)
        k = len(self.measurements)
        self.measurements.append((stamp,) + tuple(y))
        if k >= self.samples:
            return
        u = self.policy(k, stamp * 1e-9, y)
        self.commands.append((stamp, u[0], u[1]))
        self.pub.publish(self.writer.fill(stamp, u))

    def on_applied(self, msg: JointState) -> None:
        self.applied.append((cv.stamp_to_ns(msg.header.stamp),) + tuple(cv.efforts(msg)))

    def on_truth(self, msg: JointState) -> None:
        self.truth.append((cv.stamp_to_ns(msg.header.stamp),) + cv.state_from_msg(msg))

    def on_diag(self, msg: DiagnosticArray) -> None:
        self.diagnostics.extend(s for s in msg.status if s.name == 'trms/plant')
