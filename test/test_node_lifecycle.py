"""How node processes end: a stop is never a failure, and no node outlives its launcher.

- Every node of the graph (plant, reference, estimator, controller, recorder) is started and
  stopped 20 times in all, by SIGINT or SIGTERM, at moments spread from start-up to mid-run;
  every exit code is 0 and no log holds a traceback.
- ``trms run`` killed with SIGKILL mid-run: within 3 s no process of the run is left, and the
  bag it was recording is readable.
"""
import os
import signal
import subprocess
import sys
import time

import pytest

from trms_bringup.processes import NodeProcess, ros_env, write_params
from trms_bringup.graph_spec import graph_nodes
from trms_bringup.scenario import load_scenario, scenario_from_mapping
from trms_common.config import load_yaml

pytestmark = pytest.mark.graph

ROUNDS = 4


def observer_scenario():
    """The default scenario with the estimator in the loop, so the graph has every node."""
    d = load_yaml(load_scenario().path)
    d['controller'] = dict(d['controller'], source='observer')
    return scenario_from_mapping(d)


def test_nodes_stopped_by_a_signal_exit_zero_every_time(tmp_path, domain_id):
    scn = observer_scenario()
    env = ros_env(domain_id, log_dir=tmp_path / 'ros')
    codes, starts = [], 0
    for r in range(ROUNDS):
        specs = graph_nodes(scn, 'lockstep', bag=tmp_path / f'bag{r}')
        procs = []
        for i, spec in enumerate(specs):
            pfile = write_params(tmp_path / f'{spec.name}{r}.yaml', spec.fqn, spec.params)
            procs.append(NodeProcess(spec.name, spec.module, pfile,
                                     tmp_path / f'{spec.name}{r}.log', env).start())
        starts += len(procs)
        # Stop one node after another, counted from the moment it has taken over its
        # signals (before that the interpreter is still importing, and a signal has its
        # default action; the launcher's stop waits for that moment): at once (rclpy still
        # initialising, the node being built) up to the middle of the run (sample 0 goes
        # out 2 s after the graph is connected).
        up = {}
        while len(up) < len(procs):
            for p in procs:
                assert p.poll() is None, f'{p.name} ended by itself: {p.last_error()}'
                if p.name not in up and p.handles_stop():
                    up[p.name] = time.monotonic()
            time.sleep(0.01)
        for i, p in enumerate(procs):
            delay = 1.0 * ((r + i) % 4)
            time.sleep(max(0.0, up[p.name] + delay - time.monotonic()))
            sig = signal.SIGINT if (r + i) % 2 else signal.SIGTERM
            assert p.poll() is None, f'{p.name} ended by itself: {p.last_error()}'
            os.kill(p.pid, sig)
            code = p.wait(10.0)
            p.stop()
            log = p.log_path.read_text(errors='replace')
            codes.append((p.name, sig.name, delay, code))
            assert 'Traceback' not in log, f'{p.name} ({sig.name} at {delay} s):\n{log}'
    assert starts >= 20
    assert all(c == 0 for *_, c in codes), [c for c in codes if c[-1] != 0]


def test_killing_the_launcher_leaves_no_node_and_a_readable_bag(
        tmp_path, domain_id, run_processes, left_behind):
    from trms_analysis.bag import read_bag
    out = tmp_path / 'run'
    cmd = [sys.executable, '-m', 'trms_bringup.cli', 'run', 'case42_sine', '--mode', 'realtime',
           '--duration', '60', '--out', str(out), '--quiet', '--domain-id', str(domain_id)]
    launcher = subprocess.Popen(cmd, env=ros_env(log_dir=tmp_path / 'ros'),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        end = time.monotonic() + 60
        while not list((out / 'bag').glob('*.mcap')) or time.monotonic() - (end - 60) < 7.0:
            assert launcher.poll() is None, 'the run ended before it was killed'
            assert time.monotonic() < end, 'the run did not start recording'
            time.sleep(0.2)
        assert run_processes(str(out))
    finally:
        launcher.kill()
        launcher.wait()
    left = left_behind(str(out), within=3.0)
    assert not left, left
    bag = read_bag(out / 'bag')
    assert bag.finalized, bag.reason     # the recorder closed the bag on its way out
    assert bag.count('/trms/measurement') > 1000
