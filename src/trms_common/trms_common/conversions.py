"""Messages <-> plain numbers for the TRMS topics (docs/architecture.md, section 2).

The module of trms_common that imports message types, and the topic table. Stamps are integer
nanoseconds everywhere in the project; these helpers convert at the message boundary.

The layouts and their (ROS-free) readers are in ``layout.py``; the writers are here.
"""
from __future__ import annotations

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

# The readers are ROS-free (the bag reader uses them too); re-exported here for the nodes.
from .layout import (ANGLE_NAMES, NAN, ROTOR_NAMES, STATE_JOINTS, angles,  # noqa: F401
                     efforts, state_from_msg, stamp_to_ns)

# Every topic of the graph and its message type (what the recorder records from the start).
TOPICS = {
    '/trms/measurement': JointState, '/trms/applied_command': JointState,
    '/trms/state/truth': JointState, '/trms/state/estimate': JointState,
    '/trms/reference': JointTrajectory, '/trms/command': JointState,
    '/trms/controller/state': Float64MultiArray, '/trms/estop': Bool,
    '/diagnostics': DiagnosticArray, '/clock': Clock,
}


def ns_to_stamp(ns: int, out: Time | None = None) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time (filled in place when ``out`` is given)."""
    t = out if out is not None else Time()
    t.sec, t.nanosec = divmod(int(ns), 1_000_000_000)
    return t


class JointStateWriter:
    """Reuses one JointState per topic and fills it, so the 1 kHz loop builds no name lists.

    Publishing serializes the message immediately, so reusing the object is safe.
    """

    def __init__(self, names, field: str):
        self.msg = JointState()
        self.msg.name = list(names)
        self.field = field

    def fill(self, stamp_ns: int, values) -> JointState:
        ns_to_stamp(stamp_ns, self.msg.header.stamp)
        setattr(self.msg, self.field, list(values))
        return self.msg


def measurement_writer() -> JointStateWriter:
    """``/trms/measurement``: angles in ``position``."""
    return JointStateWriter(ANGLE_NAMES, 'position')


def command_writer() -> JointStateWriter:
    """``/trms/command`` and ``/trms/applied_command``: voltages in ``effort``."""
    return JointStateWriter(ROTOR_NAMES, 'effort')


class StateWriter:
    """``/trms/state/truth`` and ``/trms/state/estimate`` in the layout of the module docstring."""

    def __init__(self):
        self.msg = JointState()
        self.msg.name = list(STATE_JOINTS)

    def fill(self, stamp_ns: int, x) -> JointState:
        """``x`` = (psi, psi', phi, phi', tau1, tau2, M_R)."""
        ns_to_stamp(stamp_ns, self.msg.header.stamp)
        self.msg.position = [x[0], x[2], NAN, NAN, x[6]]
        self.msg.velocity = [x[1], x[3], x[4], x[5], NAN]
        return self.msg
