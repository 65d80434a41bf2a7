"""Helper process for test_dds_profile: a 1 kHz publisher joined by a burst of new nodes.

``python test/dds_probe.py SECONDS`` publishes a small reliable message every millisecond for
SECONDS, starts six nodes at once after a second (three subscribe to the topic, three to
another), and prints the longest ``publish()`` call (s) and when it began. ``--join TOPIC S``
is one of the joining nodes.
"""
import subprocess
import sys
import time

import rclpy
from std_msgs.msg import String


def join(topic: str, seconds: float) -> None:
    rclpy.init()
    node = rclpy.create_node('dds_probe_join')
    node.create_subscription(String, topic, lambda m: None, 20)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)


def probe(seconds: float) -> None:
    rclpy.init()
    node = rclpy.create_node('dds_probe')
    pub = node.create_publisher(String, 'probe', 20)
    msg = String(data='x' * 64)
    t0 = time.monotonic()
    worst, at, procs = 0.0, 0.0, []
    while time.monotonic() - t0 < seconds:
        if not procs and time.monotonic() - t0 > 1.0:
            procs = [subprocess.Popen([sys.executable, __file__, '--join', topic,
                                       str(seconds - 1.0)])
                     for topic in ['probe'] * 3 + ['other'] * 3]
        a = time.monotonic()
        pub.publish(msg)
        d = time.monotonic() - a
        if d > worst:
            worst, at = d, a - t0
        time.sleep(0.001)
    for p in procs:
        p.wait(timeout=30)
    print(f'{worst:.6f} {at:.3f}')


if __name__ == '__main__':
    if sys.argv[1] == '--join':
        join(sys.argv[2], float(sys.argv[3]))
    else:
        probe(float(sys.argv[1]))
