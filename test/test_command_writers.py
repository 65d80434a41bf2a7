"""One commanding writer: a second publisher of /trms/command that appears mid-run puts the
actuators at 0 V within a diagnostics period, with a latched fault that names it."""
import threading
import time

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState

from trms_analysis.bag import read_bag
from trms_bringup.graph_launch import run_scenario_graph
from trms_bringup.scenario import load_scenario
from trms_common.layout import efforts
from trms_common.ros_qos import MONITOR_QOS

pytestmark = pytest.mark.graph


def test_a_second_command_writer_stops_the_plant_and_is_named(tmp_path, domain_id):
    scn = load_scenario('case42_sine', duration=8.0)
    result = {}
    graph = threading.Thread(target=lambda: result.update(out=run_scenario_graph(
        scn, tmp_path, mode='realtime', domain_id=domain_id)))
    graph.start()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    try:
        # wait until the run's own controller drives the plant (half a second of applied
        # voltages that are not 0), however long the graph took to start
        probe = rclpy.create_node('probe', context=ctx)
        driven = []
        probe.create_subscription(
            JointState, '/trms/applied_command',
            lambda m: driven.append(1) if max(abs(v) for v in m.effort) > 0.05 else None,
            MONITOR_QOS)
        spin = SingleThreadedExecutor(context=ctx)
        spin.add_node(probe)
        end = time.monotonic() + 90
        while len(driven) < 500 and time.monotonic() < end and graph.is_alive():
            spin.spin_once(timeout_sec=0.05)
        assert len(driven) >= 500, 'the run never drove the plant'
        rogue = rclpy.create_node('rogue', namespace='/lab', context=ctx)
        rogue.create_publisher(JointState, '/trms/command', 10)
        appeared = time.time_ns()
        graph.join(120)
    finally:
        rclpy.shutdown(context=ctx)
    _, codes, _ = result['out']
    assert set(codes.values()) == {0}
    bag = read_bag(tmp_path / 'bag')
    stamps, u = bag.table('/trms/applied_command', efforts)
    before = stamps < appeared
    assert np.abs(u[before][-500:]).max() > 0.05          # the controller was driving it
    after = stamps > appeared + 1_000_000_000           # one diagnostics period later
    assert after.sum() > 500 and np.all(u[after] == 0.0)
    # the plant's diagnostics: the fault, naming the extra writer, within the next period
    named = []
    for t, d in zip(bag.publish_ns('/diagnostics'), bag.decoded('/diagnostics')):
        for st in d.status:
            vals = {kv.key: kv.value for kv in st.values}
            if st.name == 'trms/plant' and vals.get('writers') == 'True':
                named.append((t, vals['command_writers'], st.message))
    assert named, 'no diagnostics with the writers fault'
    assert named[0][0] <= appeared + 2_000_000_000
    # by name once the middleware knows the rogue's node (on a loaded machine its endpoint
    # can come a diagnostics period before its name)
    t, writers, message = next((n for n in named if '/lab/rogue' in n[1]), (None, '', ''))
    assert t is not None and t <= appeared + 3_000_000_000, named[:3]
    assert '/trms/controller' in writers and 'writers' in message
