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

from trms_common.ros_messages import ANGLE_NAMES, RawReader, skeleton

from trms_common.layout import reference_from_msg  # noqa: F401  (ROS-free; for the nodes)


def _reference(period_ns: int) -> JointTrajectory:
    msg = JointTrajectory()
    msg.joint_names = list(ANGLE_NAMES)
    p0, p1 = JointTrajectoryPoint(), JointTrajectoryPoint()
    p1.time_from_start = Duration(sec=period_ns // 1_000_000_000,
                                  nanosec=period_ns % 1_000_000_000)
    for p in (p0, p1):
        p.positions, p.velocities, p.accelerations = [0.0] * 2, [0.0] * 2, [0.0] * 2
    msg.points = [p0, p1]
    return msg


class ReferenceWriter:
    """``/trms/reference`` as CDR bytes (``trms_common.ros_messages``: the hot path)."""

    def __init__(self, period_ns: int):
        self.prototype = _reference(period_ns)
        self.pack = skeleton(self.prototype).packer(
            'header.stamp', 'points.0.positions', 'points.0.velocities',
            'points.0.accelerations', 'points.1.positions', 'points.1.velocities',
            'points.1.accelerations')

    def fill(self, stamp_ns: int, now: tuple, nxt: tuple) -> bytes:
        """``now``/``nxt``: per axis (y, y', y'', ...) at t and t + period."""
        (a, b), (c, d) = now, nxt
        return self.pack(divmod(stamp_ns, 1_000_000_000), (a[0], b[0]), (a[1], b[1]),
                         (a[2], b[2]), (c[0], d[0]), (c[1], d[1]), (c[2], d[2]))


def reference_reader(period_ns: int) -> RawReader:
    """Reads ``/trms/reference`` from a raw subscription (``reference_from_msg`` takes it)."""
    return RawReader(_reference(period_ns))


class StateArrayWriter:
    """``/trms/controller/state`` as CDR bytes: the stamp in seconds, then one value per
    label."""

    def __init__(self, labels):
        self.prototype = Float64MultiArray()
        self.prototype.layout.dim = [MultiArrayDimension(label=lb, size=1, stride=1)
                                     for lb in ('stamp_s',) + tuple(labels)]
        self.prototype.data = [0.0] * (1 + len(labels))
        self.pack = skeleton(self.prototype).packer('data')

    def fill(self, stamp_ns: int, values) -> bytes:
        """``/trms/controller/state``'s CDR bytes: the stamp (s) then ``values``."""
        return self.pack((stamp_ns * 1e-9, *values))
