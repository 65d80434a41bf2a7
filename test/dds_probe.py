"""Helper process for test_dds_profile: a 1 kHz publisher joined by a burst of new nodes.

``python test/dds_probe.py SECONDS`` publishes a small reliable message every millisecond for
SECONDS, starts six nodes at once after a second (three subscribe to the topic, three to
another), and prints the longest ``publish()`` call (s), when it began, and how many joining
processes had to be killed because they had not ended 10 s after their time. ``--join TOPIC S``
is one of the joining nodes.

The joining processes write nothing to the probe's output (a process that lingers must not
hold the test's pipes open), die with the probe, and tear their node down explicitly: left
to the interpreter's exit, Fast DDS's implicit destruction once kept one alive for more than
30 s on a loaded machine.
"""
import os
import subprocess
import sys
import time

import rclpy
from std_msgs.msg import String

from trms_common.lifetime import PARENT_PID_VAR, die_with_parent
from trms_common.ros_executor import teardown_nodes

JOIN_GRACE_S = 10.0


def join(topic: str, seconds: float) -> None:
    if not die_with_parent():
        return
    rclpy.init()
    node = rclpy.create_node('dds_probe_join')
    try:
        node.create_subscription(String, topic, lambda m: None, 20)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        teardown_nodes(None, [node])


def probe(seconds: float) -> None:
    rclpy.init()
    node = rclpy.create_node('dds_probe')
    pub = node.create_publisher(String, 'probe', 20)
    msg = String(data='x' * 64)
    env = dict(os.environ, **{PARENT_PID_VAR: str(os.getpid())})
    t0 = time.monotonic()
    worst, at, procs = 0.0, 0.0, []
    try:
        while time.monotonic() - t0 < seconds:
            if not procs and time.monotonic() - t0 > 1.0:
                procs = [subprocess.Popen([sys.executable, __file__, '--join', topic,
                                           str(seconds - 1.0)], env=env,
                                          stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL)
                         for topic in ['probe'] * 3 + ['other'] * 3]
            a = time.monotonic()
            pub.publish(msg)
            d = time.monotonic() - a
            if d > worst:
                worst, at = d, a - t0
            time.sleep(0.001)
    finally:
        killed = 0
        deadline = time.monotonic() + JOIN_GRACE_S
        for p in procs:
            try:
                p.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
                killed += 1
        teardown_nodes(None, [node])
    print(f'{worst:.6f} {at:.3f} {killed}')


if __name__ == '__main__':
    if sys.argv[1] == '--join':
        join(sys.argv[2], float(sys.argv[3]))
    else:
        probe(float(sys.argv[1]))
