"""The plant node in its own process, driven over ROS topics (lockstep unless said otherwise)."""
import math
import subprocess
import sys

import numpy as np
import pytest

from trms_bringup.graph_launch import run_plant_with_driver
from trms_bringup.processes import ros_env, write_params
from trms_bringup.graph_spec import plant_node_params
from trms_bringup.scenario import load_scenario

pytestmark = pytest.mark.graph


def scenario_params(**extra):
    scn = load_scenario('plant_open_loop')
    return scn, plant_node_params(scn, **extra)


def test_lockstep_answers_n_commands_with_n_measurements_deterministically(tmp_path, domain_id):
    scn, params = scenario_params(noise_std=2e-3)
    n = 1500
    policy = lambda k, t, y: (1.0 + 0.5 * math.sin(3 * t), 0.0)  # noqa: E731
    runs = [run_plant_with_driver(params, policy, n, tmp_path / f'run{i}',
                                  domain_id=domain_id)
            for i in range(2)]
    for r in runs:
        d = r.driver
        assert r.exit_codes == {'plant': 0}
        assert len(d.measurements) == n and len(d.commands) == n
        stamps = [m[0] for m in d.measurements]
        assert stamps == [k * 1_000_000 for k in range(n)]   # in order, none missing or doubled
        assert [a[0] for a in d.applied] == stamps            # one applied command per sample
        assert [t[0] for t in d.truth] == stamps
        # Each applied voltage is the command that answered the same sample (no fault active).
        assert np.array_equal(np.array(d.applied)[:, 1:], np.array(d.commands)[:, 1:])
    a, b = runs[0].driver, runs[1].driver
    assert a.measurements == b.measurements
    assert a.truth == b.truth
    assert a.applied == b.applied


def test_watchdog_zeroes_the_applied_voltage_within_timeout_plus_one_period(tmp_path, domain_id):
    timeout = 0.05
    scn, params = scenario_params(watchdog_timeout=timeout)
    last_valid = 300

    def policy(k, t, y):
        return (1.2, 0.3) if k <= last_valid else (math.nan, math.inf)

    r = run_plant_with_driver(params, policy, 600, tmp_path, domain_id=domain_id)
    applied = np.array(r.driver.applied)
    t = applied[:, 0] * 1e-9
    zero = np.flatnonzero((applied[:, 1] == 0.0) & (applied[:, 2] == 0.0) & (t > 0.0))
    first_zero = t[zero[0]]
    t_valid = last_valid * 1e-3
    assert np.all(applied[1:last_valid + 1, 1] == 1.2)
    assert t_valid < first_zero <= t_valid + timeout + 1e-3 + 1e-9
    assert np.all(applied[zero[0]:, 1:] == 0.0)              # latched
    last = r.driver.last_diagnostics('trms/plant')
    diag = {kv.key: kv.value for kv in last.values}
    assert diag['watchdog'] == 'True' and int(diag['rejected_commands']) == 600 - last_valid - 1
    assert 'watchdog' in last.message


def test_out_of_range_commands_are_clamped_before_the_dynamics(tmp_path, domain_id):
    scn, params = scenario_params(u_max=2.0)
    r = run_plant_with_driver(params, lambda k, t, y: (50.0, -50.0), 300, tmp_path,
                              domain_id=domain_id)
    applied = np.array(r.driver.applied)
    assert np.all(np.abs(applied[:, 1:]) <= 2.0) and np.all(applied[1:, 1] == 2.0)


def test_realtime_mode_steps_on_a_fixed_grid_and_applies_commands(tmp_path, domain_id):
    scn, params = scenario_params(mode='realtime')
    n = 800
    r = run_plant_with_driver(params, lambda k, t, y: (1.0, 0.0), n, tmp_path,
                              domain_id=domain_id)
    d = r.driver
    assert r.exit_codes == {'plant': 0}
    stamps = np.array([m[0] for m in d.measurements])
    assert len(stamps) == n and np.all(np.diff(stamps) == 1_000_000)  # absolute deadline grid
    applied = np.array(d.applied)
    assert np.count_nonzero(applied[:, 1] == 1.0) > n // 2   # commands reach the plant (ZOH)


def run_node_with(tmp_path, params=None, raw=None, domain_id=1):
    f = tmp_path / 'plant.yaml'
    if raw is not None:
        f.write_text(raw)
    else:
        write_params(f, '/trms/plant', params)
    return subprocess.run([sys.executable, '-m', 'trms_plant.plant_node', '--ros-args',
                           '--params-file', str(f)], env=ros_env(domain_id, tmp_path / 'log'),
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize('params, match', [
    ({'fidelity': 'exact'}, 'fidelity: expected one of seed, full'),
    ({'mode': 'fast'}, 'mode'),
    ({'u_max': -1.0}, 'u_max'),
    ({'disturbances': '[{channel: d7, kind: step, amplitude: 1}]'}, 'channel'),
    ({'parameter_set': 'nope'}, 'unknown set'),
])
def test_bad_value_at_start_up_is_one_line_and_non_zero_exit(tmp_path, domain_id, params, match):
    p = run_node_with(tmp_path, params, domain_id=domain_id)
    assert p.returncode == 2
    err = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith('plant_node: error:') and match in err[0]
    assert 'Traceback' not in p.stderr + p.stdout


def test_unreadable_params_file_is_one_line_and_non_zero_exit(tmp_path, domain_id):
    p = run_node_with(tmp_path, raw='/trms/plant:\n  ros__parameters:\n    rate_hz: [1,\n',
                      domain_id=domain_id)
    assert p.returncode == 2
    lines = [ln for ln in p.stderr.splitlines() if ln.startswith('plant_node:')]
    assert len(lines) == 1 and 'params file' in lines[0]
    assert 'Traceback' not in p.stderr


def test_estop_zeroes_the_output_until_reset_faults(tmp_path, domain_id):
    from std_msgs.msg import Bool
    from std_srvs.srv import Trigger

    from trms_bringup.driver_node import LockstepDriver
    from trms_bringup.graph_launch import Graph

    scn, params = scenario_params(duration=1.5)
    n = 1500
    box = {}

    def policy(k, t, y):
        if k == 300:
            box['pub'].publish(Bool(data=True))
        return (1.0, 0.0)

    with Graph(tmp_path, domain_id) as g:
        g.add('plant', 'trms_plant.plant_node', '/trms/plant', params)
        driver = g.node(LockstepDriver, policy, n)
        box['pub'] = driver.create_publisher(Bool, 'estop', 10)
        g.spin_until(lambda: len(driver.measurements) >= 700, 60.0, allow_exit=('plant',))
        client = driver.create_client(Trigger, 'reset_faults')
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(Trigger.Request())
        g.spin_until(future.done, 10.0)
        reset_at = len(driver.measurements)
        g.spin_until(lambda: driver.done, 60.0, allow_exit=('plant',))
        g.wait_exit('plant', 5.0)
        g.spin_for(0.1)
    assert future.result().success and 'estop' in future.result().message
    u = np.array(driver.applied)[:, 1]
    assert np.all(u[1:300] == 1.0)
    assert np.all(u[350:reset_at - 5] == 0.0)        # latched until the reset
    assert np.all(u[reset_at + 50:] == 1.0)          # and back once commands flow again
