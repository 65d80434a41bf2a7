"""A graph split across two hosts: the rig side (the plant) in one network namespace, the
control side (container with reference and controller, recorder) in another, joined by a veth
pair, DDS over UDP between them (trms run --part rig|control --peer ADDR)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from trms_analysis.bag import read_bag, run_data
from trms_bringup.scenario import run_scenario
from hosts import available, communicate, link_bytes, two_hosts
from trms_bringup.scenario import load_scenario

pytestmark = [pytest.mark.graph,
              pytest.mark.skipif(available() is not None, reason=str(available()))]


def side(host, part, peer, domain_id, out, scenario='case43_step'):
    cmd = host.command([sys.executable, '-m', 'trms_bringup.cli', 'run', scenario, '--part',
                        part, '--peer', peer.addr, '--domain-id', str(domain_id), '--out',
                        str(out), '--quiet'])
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_a_graph_split_across_two_hosts_runs_as_on_one(tmp_path, domain_id):
    with two_hosts() as (rig, control):
        rig_side = side(rig, 'rig', control, domain_id, tmp_path / 'rig')
        ctl_side = side(control, 'control', rig, domain_id, tmp_path / 'control')
        ctl_out, rig_out = communicate([ctl_side, rig_side], timeout=300)
        crossed = link_bytes(control)
    assert rig_side.returncode == 0, rig_out
    assert ctl_side.returncode == 0, ctl_out
    # every message between the sides went over the link: 10 s of seven 1 kHz topics
    assert crossed > 10_000_000
    # lockstep across the link is the same run as in process, bit for bit
    scn = load_scenario('case43_step')
    bag = read_bag(tmp_path / 'control' / 'bag')
    assert bag.finalized and bag.count('/trms/measurement') == scn.steps
    rd, sim = run_data(bag), run_scenario(scn).run_data(1_000_000)
    for field in ('measurement', 'reference', 'command', 'applied', 'truth'):
        assert np.array_equal(getattr(rd, field), getattr(sim, field)), field
    # and within the control bounds (ISMC on case 4.3: settling < 6 s, overshoot < 5 %)
    metrics = json.loads((tmp_path / 'control' / 'metrics.json').read_text())
    for axis in ('pitch', 'yaw'):
        assert metrics[axis]['settling_time'] < 6.0 and metrics[axis]['overshoot_pct'] < 5.0
