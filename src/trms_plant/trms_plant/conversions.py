"""Messages <-> plain numbers for the TRMS topics (DESIGN section 2).

The only core-adjacent module of trms_plant that imports message types. Stamps are integer
nanoseconds everywhere in the project; these helpers convert at the message boundary.

Layout of ``/trms/state/truth`` and ``/trms/state/estimate`` (JointState):

======================  ==========================  =============================
name                    position                    velocity
======================  ==========================  =============================
pitch                   psi (rad)                   psi' (rad/s)
yaw                     phi (rad)                   phi' (rad/s)
main_rotor              NaN (rotor angle unknown)   tau1 (main rotor state)
tail_rotor              NaN                         tau2 (tail rotor state)
cross_reaction          M_R (N m)                   NaN
======================  ==========================  =============================
"""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

ANGLE_NAMES = ['pitch', 'yaw']
ROTOR_NAMES = ['main_rotor', 'tail_rotor']
STATE_JOINTS = ['pitch', 'yaw', 'main_rotor', 'tail_rotor', 'cross_reaction']
NAN = math.nan


def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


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


def state_from_msg(msg: JointState) -> tuple:
    """Inverse of :class:`StateWriter` (by name, so a reordered message still reads right)."""
    idx = {n: i for i, n in enumerate(msg.name)}
    p, v = msg.position, msg.velocity

    def get(arr, name):
        i = idx.get(name)
        return arr[i] if i is not None and i < len(arr) else NAN

    return (get(p, 'pitch'), get(v, 'pitch'), get(p, 'yaw'), get(v, 'yaw'),
            get(v, 'main_rotor'), get(v, 'tail_rotor'), get(p, 'cross_reaction'))


def efforts(msg: JointState) -> tuple:
    """(u1, u2) from a command JointState, by name; a missing or short message gives NaN."""
    e = msg.effort
    if msg.name == ROTOR_NAMES and len(e) == 2:
        return e[0], e[1]
    idx = {n: i for i, n in enumerate(msg.name)}
    out = []
    for n in ROTOR_NAMES:
        i = idx.get(n)
        out.append(e[i] if i is not None and i < len(e) else NAN)
    return out[0], out[1]


def angles(msg: JointState) -> tuple:
    """(psi, phi) from a measurement JointState, by name."""
    p = msg.position
    if msg.name == ANGLE_NAMES and len(p) == 2:
        return p[0], p[1]
    idx = {n: i for i, n in enumerate(msg.name)}
    return tuple(p[idx[n]] if n in idx and idx[n] < len(p) else NAN for n in ANGLE_NAMES)
