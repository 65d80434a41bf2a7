"""A lockstep graph started node by node, in a shuffled order, each in its own process as
``ros2 run`` users start them, with the plant told only the names of the nodes it needs
(``start_nodes``, no peer count anywhere): the bag equals ``trms run``'s, bit for bit."""
import random
import time

import numpy as np
import pytest
import yaml

from trms_analysis.bag import read_bag, run_data
from trms_bringup.graph_launch import run_scenario_graph
from trms_bringup.processes import NodeProcess, ros_env, stop_all
from trms_bringup.scenario import load_scenario

pytestmark = pytest.mark.graph
COUNTS = ('start_peers', 'start_command_peers', 'start_applied_peers', 'start_state_peers',
          'start_clock_peers')
MODULES = {'recorder': 'trms_analysis.recorder_node', 'plant': 'trms_plant.plant_node',
           'reference': 'trms_control.reference_node',
           'controller': 'trms_control.controller_node'}


def by_hand_params(run_dir, out_dir, bag):
    """``trms run``'s params files of each node, with every peer count gone: the plant names
    the nodes it waits for instead."""
    files = {}
    for name in MODULES:
        doc = yaml.safe_load((run_dir / 'params' / f'{name}.yaml').read_text())
        (fqn, section), = doc.items()
        p = section['ros__parameters']
        if name == 'plant':
            for key in COUNTS:
                p[key] = 0
            p['start_nodes'] = 'recorder reference controller'
        p.pop('start_subscribers', None)
        if name == 'recorder':
            p['bag'] = str(bag)
        files[name] = out_dir / f'{name}.yaml'
        files[name].write_text(yaml.safe_dump({fqn: section}))
    return files


def test_nodes_started_by_hand_in_any_order_find_each_other(tmp_path, domain_id):
    scn = load_scenario('case43_step', duration=1.0)
    ref, codes, _ = run_scenario_graph(scn, tmp_path / 'run', domain_id=domain_id,
                                       layout='isolated')
    assert set(codes.values()) == {0}
    bag = tmp_path / 'hand' / 'bag'
    (tmp_path / 'hand').mkdir()
    files = by_hand_params(tmp_path / 'run', tmp_path / 'hand', bag)
    order = list(MODULES)
    random.Random(time.time_ns()).shuffle(order)     # named in every failure's message
    print('start order:', ' '.join(order))
    env = ros_env(domain_id, tmp_path / 'hand' / 'ros_log')
    procs = []
    try:
        for name in order:
            procs.append(NodeProcess(name, MODULES[name], files[name],
                                     tmp_path / 'hand' / f'{name}.log', env).start())
            time.sleep(0.5)
        plant = next(p for p in procs if p.name == 'plant')
        assert plant.wait(120) == 0, plant.last_error()
    finally:
        codes = stop_all(procs)
    assert set(codes.values()) == {0}, (order, codes)
    got = run_data(read_bag(bag))
    for field in ('stamp_ns', 'measurement', 'reference', 'command', 'applied', 'truth'):
        assert np.array_equal(getattr(got, field), getattr(ref, field)), (order, field)
