"""The project's Fast DDS profile: set for every node started, and what it is for."""
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from trms_bringup.processes import DDS_PROFILE_VAR, dds_profile, ros_env

PROBE = Path(__file__).with_name('dds_probe.py')
NS = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_node_processes_get_the_profile_unless_one_is_set():
    assert ros_env(7, base={})[DDS_PROFILE_VAR] == str(dds_profile())
    assert ros_env(7, base={DDS_PROFILE_VAR: '/lab/own.xml'})[DDS_PROFILE_VAR] == '/lab/own.xml'


def test_the_profile_keeps_both_transports_and_shortens_the_port_health_check():
    root = ET.parse(dds_profile()).getroot()
    kinds = {d.findtext('f:transport_id', namespaces=NS): d.findtext('f:type', namespaces=NS)
             for d in root.iterfind('.//f:transport_descriptor', NS)}
    assert sorted(kinds.values()) == ['SHM', 'UDPv4']
    used = [e.text for e in root.iterfind('.//f:userTransports/f:transport_id', NS)]
    assert sorted(used) == sorted(kinds)
    assert root.findtext('.//f:useBuiltinTransports', namespaces=NS) == 'false'
    assert int(root.findtext('.//f:healthy_check_timeout_ms', namespaces=NS)) == 100


@pytest.mark.graph
def test_a_burst_of_new_nodes_does_not_stall_a_1khz_publisher(domain_id, tmp_path):
    # With Fast DDS's default 1000 ms health check the publisher stopped for 0.33 s about 2.5 s
    # after the burst in 3 of 4 runs of this probe; with the profile's 100 ms, at most 31 ms.
    out = subprocess.run([sys.executable, str(PROBE), '6'], env=ros_env(domain_id, tmp_path),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr[-2000:]
    worst, at, killed = (float(v) for v in out.stdout.split()[-3:])
    # A joining process that outlives its time is the helper's exit, not the publisher's
    # stall (the probe kills it and counts it); said, not judged.
    print(f'longest publish {worst * 1e3:.1f} ms at {at:.2f} s; joins killed: {killed:.0f}')
    assert worst < 0.1
