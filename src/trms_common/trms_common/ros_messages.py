"""Messages <-> plain numbers for the TRMS topics (docs/architecture.md, section 2).

The module of trms_common that imports message types, and the topic table. Stamps are integer
nanoseconds everywhere in the project; these helpers convert at the message boundary.

The layouts and their (ROS-free) readers are in ``layout.py``; the writers are here.
"""
from __future__ import annotations

from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from .cdr import Skeleton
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


# -- the hot path: CDR bytes in and out ------------------------------------------------------
# The 1 kHz topics are published as CDR bytes packed into their skeleton (publish() takes
# bytes as they are) and read from raw subscriptions through a reused view: no message
# object, no conversion from Python to C and back (about 10 us a message, a fifth of a
# lockstep step; docs/performance.md). Every message on the wire is the message publishing
# the object gives, field for field and of the same length (only the alignment gaps may hold
# other bytes; tests check it with rosbags), so every other reader sees no difference.

def skeleton(prototype) -> Skeleton:
    """The skeleton of ``prototype``'s topic: its names and lengths, any values."""
    return Skeleton(type_name(type(prototype)), serialize_message(prototype))


def type_name(cls) -> str:
    """``sensor_msgs.msg.JointState`` -> ``sensor_msgs/msg/JointState``."""
    return f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}'


class RawReader:
    """Reads the CDR bytes of a raw subscription: a message-shaped view (reused: read it
    before the next message) when they have the prototype's skeleton, else the message
    deserialized (another publisher's names or lengths). The layout readers take either."""

    def __init__(self, prototype):
        self.cls = type(prototype)
        self.read = skeleton(prototype).reader()

    def __call__(self, raw: bytes):
        view = self.read(raw)
        return view if view is not None else deserialize_message(raw, self.cls)

    def subscribe(self, node, topic: str, callback, qos):
        """A raw subscription whose ``callback`` gets what this reader reads."""
        read = self.__call__
        return node.create_subscription(self.cls, topic, lambda raw: callback(read(raw)), qos,
                                        raw=True)


def _joint_state(names, **fields) -> JointState:
    msg = JointState()
    msg.name = list(names)
    for field, n in fields.items():
        setattr(msg, field, [0.0] * n)
    return msg


class JointStateWriter:
    """One topic's JointState as CDR bytes: the stamp and ``field``'s values packed into the
    skeleton of a message with ``names`` (as many values as names)."""

    def __init__(self, names, field: str):
        self.prototype = _joint_state(names, **{field: len(names)})
        self.pack = skeleton(self.prototype).packer('header.stamp', field)

    def fill(self, stamp_ns: int, values) -> bytes:
        """The message's CDR bytes with ``stamp_ns`` and ``values`` in its field (no message
        object built)."""
        return self.pack(divmod(stamp_ns, 1_000_000_000), values)


def measurement_writer() -> JointStateWriter:
    """``/trms/measurement``: angles in ``position``."""
    return JointStateWriter(ANGLE_NAMES, 'position')


def command_writer() -> JointStateWriter:
    """``/trms/command`` and ``/trms/applied_command``: voltages in ``effort``."""
    return JointStateWriter(ROTOR_NAMES, 'effort')


def measurement_reader() -> RawReader:
    """A raw reader of ``/trms/measurement`` (angles from the CDR bytes)."""
    return RawReader(measurement_writer().prototype)


def command_reader() -> RawReader:
    """A raw reader of ``/trms/command`` and ``/trms/applied_command`` (voltages)."""
    return RawReader(command_writer().prototype)


class StateWriter:
    """``/trms/state/truth`` and ``/trms/state/estimate`` in the layout of ``layout.py``."""

    def __init__(self):
        n = len(STATE_JOINTS)
        self.prototype = _joint_state(STATE_JOINTS, position=n, velocity=n)
        self.pack = skeleton(self.prototype).packer('header.stamp', 'position', 'velocity')

    def fill(self, stamp_ns: int, x) -> bytes:
        """``x`` = (psi, psi', phi, phi', tau1, tau2, M_R)."""
        return self.pack(divmod(stamp_ns, 1_000_000_000), (x[0], x[2], NAN, NAN, x[6]),
                         (x[1], x[3], x[4], x[5], NAN))


def state_reader() -> RawReader:
    """A raw reader of ``/trms/state/truth`` and ``/trms/state/estimate``."""
    return RawReader(StateWriter().prototype)


class ClockWriter:
    """``/clock`` as CDR bytes."""

    def __init__(self):
        self.pack = skeleton(Clock()).packer('clock')

    def fill(self, stamp_ns: int) -> bytes:
        """``/clock``'s CDR bytes at ``stamp_ns``."""
        return self.pack(divmod(stamp_ns, 1_000_000_000))


def clock_reader() -> RawReader:
    """A raw reader of ``/clock``."""
    return RawReader(Clock())
