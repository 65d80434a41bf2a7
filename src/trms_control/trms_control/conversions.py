"""Messages <-> numbers for ``/trms/reference`` and ``/trms/controller/state``.

``/trms/reference`` (trajectory_msgs/JointTrajectory): ``joint_names`` [pitch, yaw];
``points[0]`` holds y_d, y_d', y_d'' (positions, velocities, accelerations) at ``header.stamp``;
``points[1]`` the same one period later (``time_from_start`` = the period), from which the
controller takes y_d''' as a difference quotient.

``/trms/controller/state`` (std_msgs/Float64MultiArray): one value per
``layout.dim[i].label`` (size 1 each); the first is ``stamp_s``, the stamp of the measurement
the command answered.
"""
from __future__ import annotations

from builtin_interfaces.msg import Duration
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from trms_common.conversions import ANGLE_NAMES, ns_to_stamp

from trms_common.layout import reference_from_msg  # noqa: F401  (ROS-free; for the nodes)


class ReferenceWriter:
    def __init__(self, period_ns: int):
        self.msg = JointTrajectory()
        self.msg.joint_names = list(ANGLE_NAMES)
        p0, p1 = JointTrajectoryPoint(), JointTrajectoryPoint()
        p1.time_from_start = Duration(sec=period_ns // 1_000_000_000,
                                      nanosec=period_ns % 1_000_000_000)
        self.msg.points = [p0, p1]

    def fill(self, stamp_ns: int, now: tuple, nxt: tuple) -> JointTrajectory:
        """``now``/``nxt``: per axis (y, y', y'', ...) at t and t + period."""
        ns_to_stamp(stamp_ns, self.msg.header.stamp)
        for point, sample in zip(self.msg.points, (now, nxt)):
            point.positions = [sample[0][0], sample[1][0]]
            point.velocities = [sample[0][1], sample[1][1]]
            point.accelerations = [sample[0][2], sample[1][2]]
        return self.msg


class StateArrayWriter:
    def __init__(self, labels):
        self.msg = Float64MultiArray()
        self.msg.layout.dim = [MultiArrayDimension(label=lb, size=1, stride=1)
                               for lb in ('stamp_s',) + tuple(labels)]

    def fill(self, stamp_ns: int, values) -> Float64MultiArray:
        self.msg.data = [stamp_ns * 1e-9] + [float(v) for v in values]
        return self.msg
