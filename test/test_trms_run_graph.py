"""``trms run`` end to end: determinism across layouts, graph == in-process, the three laws, a
node killed (isolated layout) or failing (container layout)."""
import copy
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from trms_analysis import report
from trms_bringup import cli
from trms_bringup.graph_launch import run_scenario_graph
from trms_bringup.scenario import load_scenario, scenario_from_mapping
from trms_common.config import load_yaml

pytestmark = pytest.mark.graph


def short(name, **changes):
    d = copy.deepcopy(load_yaml(load_scenario(name).path))
    for k, v in changes.items():
        if isinstance(v, dict):
            d[k].update(v)
        else:
            d[k] = v
    return d


def test_lockstep_runs_are_identical_in_both_layouts(tmp_path, domain_id):
    """A container run and a process-per-node run of one scenario give the same bag, bit for
    bit (and so does a second run: the graph is deterministic)."""
    scn = scenario_from_mapping(short('case41_step_disturbance', duration=2.0,
                                      plant={'noise_std': 1e-3},
                                      controller={'source': 'observer'}))
    a, codes_a, _ = run_scenario_graph(scn, tmp_path / 'a', domain_id=domain_id,
                                       layout='container')
    b, codes_b, _ = run_scenario_graph(scn, tmp_path / 'b', domain_id=domain_id,
                                       layout='isolated')
    assert set(codes_a) == {'container'} and set(codes_b) == {
        'recorder', 'plant', 'reference', 'estimator', 'controller'}
    assert set(codes_a.values()) == set(codes_b.values()) == {0}
    for field in ('stamp_ns', 'measurement', 'reference', 'command', 'applied', 'truth',
                  'estimate'):
        x, y = getattr(a, field), getattr(b, field)
        assert np.all(np.isfinite(x)), field
        assert np.array_equal(x, y), field
    assert np.all(np.isfinite(a.command)) and np.any(a.measurement != 0)


def test_trms_run_equals_trms_sim(tmp_path, domain_id, capsys):
    f = tmp_path / 'scn.yaml'
    f.write_text(yaml.safe_dump(short('case41_step_disturbance', duration=6.0,
                                      plant={'noise_std': 5e-4},
                                      controller={'source': 'observer'})))
    assert cli.main(['run', str(f), '--out', str(tmp_path / 'run'), '--quiet',
                     '--domain-id', str(domain_id)]) == 0
    assert cli.main(['sim', str(f), '--out', str(tmp_path / 'sim'), '--quiet']) == 0
    a = np.genfromtxt(tmp_path / 'run' / 'trajectory.csv', delimiter=',', names=True)
    b = np.genfromtxt(tmp_path / 'sim' / 'trajectory.csv', delimiter=',', names=True)
    assert a.size == b.size == 6000
    for name in a.dtype.names:
        assert np.nanmax(np.abs(a[name] - b[name])) <= 1e-9, name
    out = capsys.readouterr().out
    assert out.count('IAE') == 2


@pytest.mark.parametrize('law', ['smc', 'ismc', 'tsmc'])
def test_each_law_completes_case_41_within_the_control_bounds(tmp_path, domain_id, law):
    """The step (t = 0) is judged before the disturbance (t = 5 s) with the control issue's
    bounds; the disturbance must then be rejected by the end of the run."""
    scn = load_scenario('case41_step_disturbance', law=law, duration=9.0)
    data, codes, _ = run_scenario_graph(scn, tmp_path, domain_id=domain_id)
    assert set(codes.values()) == {0}
    assert data.complete().all(), 'a sample without reference, applied voltage or state'
    before = data.t < 5.0
    m = report.run_metrics(data.t[before], data.truth[before][:, [0, 2]],
                           data.reference[before], data.applied[before])
    for axis in ('pitch', 'yaw'):
        assert m[axis]['settling_time'] <= 6.0, (axis, m[axis])
        assert m[axis]['overshoot_pct'] < 5.0, (axis, m[axis])
    assert np.max(np.abs(data.applied)) <= 2.5 and np.max(np.abs(data.command)) <= 2.5
    end = data.t > 8.0
    for axis, amp in ((0, 0.2), (1, 0.5)):
        assert np.max(np.abs(data.truth[end, 2 * axis] - amp)) < 0.02 * amp


def children(pid):
    out = subprocess.run(['pgrep', '-P', str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def test_a_killed_node_stops_the_run_and_is_named(tmp_path, domain_id):
    env = dict(os.environ, ROS_LOG_DIR=str(tmp_path / 'roslog'))
    cmd = [sys.executable, '-m', 'trms_bringup.cli', 'run', '--duration', '60', '--quiet',
           '--layout', 'isolated', '--out', str(tmp_path / 'run'), '--domain-id', str(domain_id)]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        deadline = time.monotonic() + 60
        victim = None
        while victim is None and time.monotonic() < deadline:
            for pid in children(proc.pid):
                args = open(f'/proc/{pid}/cmdline').read()
                if 'trms_control.controller_node' in args:
                    victim = pid
            time.sleep(0.2)
        assert victim is not None, 'controller process not found'
        time.sleep(2.0)                        # let the run get going
        nodes = children(proc.pid)
        os.kill(victim, signal.SIGKILL)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1
    line = [ln for ln in err.splitlines() if 'error' in ln]
    assert line and 'controller' in line[0] and 'exited' in line[0], err
    time.sleep(0.5)
    alive = [p for p in nodes if p != victim and os.path.exists(f'/proc/{p}')
             and open(f'/proc/{p}/stat').read().split()[2] != 'Z']
    assert not alive, 'processes left behind'


FAILING = """
from rclpy.node import Node


class FailingNode(Node):
    def __init__(self, **kwargs):
        super().__init__('failing', namespace='trms', **kwargs)
        self.create_timer(1.5, self.fail)

    def fail(self):
        raise ZeroDivisionError('a bug in a callback')
"""


def test_a_node_failing_in_the_container_is_named_and_stops_it(tmp_path, domain_id):
    """The container runs the graph with one node of the test's own that raises in a callback
    1.5 s in: the container names it, closes every node and exits 1."""
    from trms_bringup.processes import ros_env, write_params_file
    from trms_bringup.graph_spec import graph_nodes, graph_processes
    (tmp_path / 'failing_node.py').write_text(FAILING)
    scn = load_scenario('case41_step_disturbance', duration=30.0)
    (proc,) = graph_processes(graph_nodes(scn, 'lockstep', bag=tmp_path / 'bag'))
    params = write_params_file(tmp_path / 'container.yaml', proc.params())
    env = ros_env(domain_id, log_dir=tmp_path / 'ros')
    env['PYTHONPATH'] = os.pathsep.join([str(tmp_path), env.get('PYTHONPATH', '')])
    t0 = time.monotonic()
    run = subprocess.run([sys.executable, '-m', 'trms_bringup.container', *proc.args,
                          'failing_node:FailingNode', '--ros-args', '--params-file', str(params)],
                         env=env, capture_output=True, text=True, timeout=60)
    assert run.returncode == 1, run.stderr
    assert ('trms_container: error: node /trms/failing failed: ZeroDivisionError: a bug in a '
            'callback') in run.stderr
    assert 'Traceback' not in run.stderr
    assert time.monotonic() - t0 < 20
    from trms_analysis.bag import read_bag
    assert read_bag(tmp_path / 'bag').finalized      # the recorder inside was closed too
