"""The JointState layouts of the TRMS topics, read from any message-shaped object (no ROS import).

The readers only use attributes (``name``, ``position``, ``velocity``, ``effort``, ``stamp``), so
the nodes apply them to rclpy messages and the bag reader to decoded bags: one definition of
each layout. A bag topic is read as a batch whose fields are columns (``position[i]`` is joint
i over all messages, ``stamp.sec`` an integer array); the readers then return columns. The
writers, which need the message types, are in ``messages``.

Layout of ``/trms/state/truth`` and ``/trms/state/estimate``:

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

ANGLE_NAMES = ['pitch', 'yaw']
ROTOR_NAMES = ['main_rotor', 'tail_rotor']
STATE_JOINTS = ['pitch', 'yaw', 'main_rotor', 'tail_rotor', 'cross_reaction']
NAN = math.nan


def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds (Python ints or int64 arrays)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def state_from_msg(msg) -> tuple:
    """Inverse of :class:`StateWriter` (by name, so a reordered message still reads right)."""
    p, v = msg.position, msg.velocity
    if isinstance(msg.name, list) and msg.name == STATE_JOINTS and len(p) == len(v) == 5:
        return (p[0], v[0], p[1], v[1], v[2], v[3], p[4])     # the writer's own order
    idx = {n: i for i, n in enumerate(msg.name)}

    def get(arr, name):
        i = idx.get(name)
        return arr[i] if i is not None and i < len(arr) else NAN

    return (get(p, 'pitch'), get(v, 'pitch'), get(p, 'yaw'), get(v, 'yaw'),
            get(v, 'main_rotor'), get(v, 'tail_rotor'), get(p, 'cross_reaction'))


def efforts(msg) -> tuple:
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


def angles(msg) -> tuple:
    """(psi, phi) from a measurement JointState, by name."""
    p = msg.position
    if msg.name == ANGLE_NAMES and len(p) == 2:
        return p[0], p[1]
    idx = {n: i for i, n in enumerate(msg.name)}
    return tuple(p[idx[n]] if n in idx and idx[n] < len(p) else NAN for n in ANGLE_NAMES)


def reference_from_msg(msg) -> tuple:
    """(stamp_ns, now, next, period_s) from a ``/trms/reference`` JointTrajectory (any
    message-shaped object: rclpy or rosbags), now/next per axis (y, y', y'')."""
    p0, p1 = msg.points[0], msg.points[1]
    d = p1.time_from_start
    period = d.sec + d.nanosec * 1e-9
    now = tuple((p0.positions[i], p0.velocities[i], p0.accelerations[i]) for i in (0, 1))
    nxt = tuple((p1.positions[i], p1.velocities[i], p1.accelerations[i]) for i in (0, 1))
    return stamp_to_ns(msg.header.stamp), now, nxt, period
