"""What one 1 kHz message costs between processes here: the floor under the graph's speed.

Usage: .venv/bin/python bench/delivery_cost.py [--messages 3000]

1. Fan-out: a JointState (the truth layout) published at 1 kHz to 0, 1, 2 and 3 reader
   processes (reliable, keep last 1000, the graph's QoS; each reader an rclpy node on the
   EventsExecutor, as the graph's nodes are). Per message: time inside ``publish()``
   (p50/p99) and CPU of the publisher and of the readers (from /proc, user + system).
2. Ping-pong: a message to an echo process and back, 2000 times; round trip p50/p99 and CPU
   per round trip (both processes).

The JSON ends with ``per_delivery_cpu_us`` (the extra CPU, publisher and reader together, that
one more reader costs per message) and what it implies for a lockstep run, whose step is
``deliveries_per_lockstep_step`` deliveries (truth source, recorder on) on two cores.
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

from cpu import cpu_seconds

# truth x2, measurement, /clock x2, applied, reference x2, command x2, controller state
DELIVERIES_PER_LOCKSTEP_STEP = 11


def reader(topic: str, echo: str | None) -> int:
    """A reader process (echoing back when asked), run like the graph's nodes until SIGINT."""
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from trms_common.ros_entry import run_node
    from trms_common.ros_qos import SENSOR_QOS

    class Reader(Node):
        def __init__(self):
            super().__init__('delivery_reader')
            pub = self.create_publisher(JointState, echo, SENSOR_QOS) if echo else None
            self.create_subscription(JointState, topic,
                                     pub.publish if pub else (lambda m: None), SENSOR_QOS)

    return run_node('delivery_reader', Reader)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--messages', type=int, default=3000)
    ap.add_argument('--reader', help=argparse.SUPPRESS)
    ap.add_argument('--echo', help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.reader:
        raise SystemExit(reader(args.reader, args.echo))

    from trms_bringup.processes import DomainLease, ros_env
    lease = DomainLease()
    env = ros_env(lease.domain_id)
    os.environ.update(env)
    import rclpy
    from sensor_msgs.msg import JointState
    from trms_common import ros_messages
    from trms_common.ros_entry import GIL_SWITCH_S
    from trms_common.ros_executor import make_executor, teardown_nodes
    from trms_common.ros_qos import SENSOR_QOS
    sys.setswitchinterval(GIL_SWITCH_S)
    rclpy.init()
    node = rclpy.create_node('delivery_cost')
    me = os.getpid()
    writer = ros_messages.StateWriter()
    x = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)

    def start(*extra):
        return subprocess.Popen([sys.executable, __file__, *extra], env=env)

    def stop(procs):
        for p in procs:
            p.send_signal(2)
        for p in procs:
            p.wait(timeout=10)

    def wait_for(cond, what, timeout=20.0):
        end = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > end:
                raise SystemExit(f'delivery_cost: {what} did not connect')
            time.sleep(0.05)
        time.sleep(1.0)                     # discovery settles

    out = {'bench': 'delivery_cost', 'messages': args.messages, 'fanout': []}
    for k in range(4):
        topic = f'fanout{k}'
        pub = node.create_publisher(JointState, topic, SENSOR_QOS)
        procs = [start('--reader', topic) for _ in range(k)]
        wait_for(lambda: pub.get_subscription_count() >= k, f'{k} readers')
        durations = np.empty(args.messages)
        c0 = [cpu_seconds(me)] + [cpu_seconds(p.pid) for p in procs]
        period = 1_000_000
        t0 = time.monotonic_ns()
        for i in range(args.messages):
            wait = t0 + i * period - time.monotonic_ns()
            if wait > 0:
                time.sleep(wait * 1e-9)
            msg = writer.fill(i * period, x)
            a = time.perf_counter_ns()
            pub.publish(msg)
            durations[i] = time.perf_counter_ns() - a
        time.sleep(0.2)
        c1 = [cpu_seconds(me)] + [cpu_seconds(p.pid) for p in procs]
        stop(procs)
        node.destroy_publisher(pub)
        per = [(b - a) / args.messages * 1e6 for a, b in zip(c0, c1)]
        out['fanout'].append({
            'readers': k, 'publish_p50_us': round(float(np.percentile(durations, 50)) * 1e-3, 1),
            'publish_p99_us': round(float(np.percentile(durations, 99)) * 1e-3, 1),
            'publisher_cpu_us_per_message': round(per[0], 1),
            'reader_cpu_us_per_message': [round(v, 1) for v in per[1:]]})

    # Ping-pong through an echo process.
    got = []
    ping = node.create_publisher(JointState, 'ping', SENSOR_QOS)
    node.create_subscription(JointState, 'pong', got.append, SENSOR_QOS)
    ex = make_executor()
    ex.add_node(node)
    echo = start('--reader', 'ping', '--echo', 'pong')
    wait_for(lambda: ping.get_subscription_count() >= 1 and echo.poll() is None, 'the echo')
    n = min(args.messages, 2000)
    rtt = np.empty(n)
    c0 = (cpu_seconds(me), cpu_seconds(echo.pid))
    for i in range(n):
        a = time.perf_counter_ns()
        ping.publish(writer.fill(i, x))
        end = time.monotonic() + 1.0
        while len(got) <= i and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        rtt[i] = time.perf_counter_ns() - a
    c1 = (cpu_seconds(me), cpu_seconds(echo.pid))
    stop([echo])
    out['ping_pong'] = {'round_trips': n, 'answered': len(got),
                        'rtt_p50_us': round(float(np.percentile(rtt, 50)) * 1e-3, 1),
                        'rtt_p99_us': round(float(np.percentile(rtt, 99)) * 1e-3, 1),
                        'cpu_us_per_round_trip': round(((c1[0] - c0[0]) + (c1[1] - c0[1]))
                                                       / n * 1e6, 1)}
    f = out['fanout']
    extra = [(f[i + 1]['publisher_cpu_us_per_message'] - f[i]['publisher_cpu_us_per_message'])
             + f[i + 1]['reader_cpu_us_per_message'][-1] for i in range(3)]
    per_delivery = float(np.mean(extra))
    step = DELIVERIES_PER_LOCKSTEP_STEP * per_delivery
    out['per_delivery_cpu_us'] = round(per_delivery, 1)
    out['deliveries_per_lockstep_step'] = DELIVERIES_PER_LOCKSTEP_STEP
    out['lockstep_cpu_us_per_step_deliveries_only'] = round(step, 1)
    out['lockstep_rtf_bound_two_cores'] = round(2.0 * 1000.0 / step, 2)
    print(json.dumps(out, indent=2))
    teardown_nodes(ex, [node])
    lease.release()


if __name__ == '__main__':
    main()
