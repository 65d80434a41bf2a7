"""Who can find the graph: by default only this machine (ROS_AUTOMATIC_DISCOVERY_RANGE
LOCALHOST); --peer ADDR opens it to that host. A probe node in a second network namespace,
joined to the graph's by a veth pair, is the other machine on the lab network."""
import json
import os
import subprocess
import sys

import pytest

from hosts import available, communicate, two_hosts

pytestmark = [pytest.mark.graph,
              pytest.mark.skipif(available() is not None, reason=str(available()))]

PROBE = '''
import json, sys, time, rclpy
from trms_common.ros_executor import teardown_nodes
rclpy.init()
node = rclpy.create_node('probe')
seen, end = set(), time.monotonic() + float(sys.argv[1])
while time.monotonic() < end:
    seen |= {t for t, _ in node.get_topic_names_and_types() if t.startswith('/trms/')}
    time.sleep(0.1)
print(json.dumps(sorted(seen)), flush=True)
teardown_nodes(None, [node])          # explicitly: Fast DDS's teardown at exit once hung 30 s
'''


def probe_env(domain_id, peer=None) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS',
                        'FASTRTPS_DEFAULT_PROFILES_FILE')}
    env['ROS_DOMAIN_ID'] = str(domain_id)       # a machine with ROS defaults: the subnet
    env.setdefault('HOME', '/tmp')
    if peer:
        env['ROS_STATIC_PEERS'] = peer
    return env


@pytest.mark.parametrize('opened', [False, True], ids=['default', 'peer'])
def test_a_graph_is_found_from_another_host_only_when_opened_to_it(tmp_path, domain_id, opened):
    with two_hosts() as (rig, lab):
        cmd = [sys.executable, '-m', 'trms_bringup.cli', 'run', 'case42_sine', '--mode',
               'realtime', '--duration', '5', '--domain-id', str(domain_id), '--out',
               str(tmp_path / 'run'), '--quiet'] + (['--peer', lab.addr] if opened else [])
        graph = subprocess.Popen(rig.command(cmd), stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, text=True)
        probe = subprocess.Popen(lab.command([sys.executable, '-c', PROBE, '8']),
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                 env=probe_env(domain_id, rig.addr if opened else None))
        seen_out, graph_out = communicate([probe, graph], timeout=120)
    assert graph.returncode == 0, graph_out
    assert probe.returncode == 0, seen_out
    seen = json.loads(seen_out.strip().splitlines()[-1])
    if opened:
        assert '/trms/measurement' in seen and '/trms/command' in seen
    else:
        assert seen == []
