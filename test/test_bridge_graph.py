"""The bridge node against the device emulator on a pty, in realtime: tracking through the
bridge, the watchdog when commands stop, and a port that vanishes and comes back; each with
the emulator's own device logic and with the reference firmware's C core behind the same pty
(``--device firmware``), held to the same bounds."""
import copy
import json
import time

import numpy as np
import pytest
import yaml
from std_srvs.srv import Trigger

from trms_bringup import cli
from trms_bringup.driver_node import LockstepDriver
from trms_bringup.graph_launch import Graph
from trms_bringup.graph_spec import bridge_node_params, emulator_args
from trms_bringup.scenario import load_scenario, scenario_from_mapping
from trms_common.config import load_yaml

pytestmark = pytest.mark.graph
PERIOD = 1e-3


DEVICES = ['python', 'firmware']


def rig_mapping(device: str) -> dict:
    d = copy.deepcopy(load_yaml(load_scenario('rig_emulated_step').path))
    d['bridge']['emulator'] = dict(d['bridge'].get('emulator') or {}, device=device)
    return d


def rig(device: str, **plant):
    d = rig_mapping(device)
    d['plant'].update(plant)
    return scenario_from_mapping(d)


def bridge_graph(g, scn, link, policy, samples):
    g.add_process('emulator', 'trms_bridge.emulator', emulator_args(scn, str(link)))
    g.wait_for_path(link, 'emulator')
    g.add('bridge', 'trms_bridge.bridge_node', '/trms/bridge',
          bridge_node_params(scn, str(link), duration=0.0, start_peers=1))
    return g.node(LockstepDriver, policy, samples)


def diag_values(driver):
    return [({kv.key: kv.value for kv in s.values}, s.level[0] if isinstance(s.level, bytes)
             else s.level, s.message) for s in driver.diagnostics.get('trms/plant', [])]


# The tracking claim is about control through the rig path (protocol, zeroing, calibration,
# safety, observer, law), not about this machine's 1 kHz timing. Six processes (emulator,
# bridge, estimator, reference, controller, recorder) at 1 kHz need most of two cores here, so
# with one core busy the loop fell to 4-28 % on time and the watchdog tripped in 2 runs of 3.
# At 250 Hz the same path kept 99.8-100 % on time with one core busy; the 1 kHz figures of the
# realtime graph are bench/loop_latency.py's, never assertions here.
RIG_TEST_RATE_HZ = 250


@pytest.mark.parametrize('device', DEVICES)
def test_ismc_tracks_a_pitch_step_through_the_bridge(tmp_path, domain_id, device):
    out = tmp_path / 'run'
    d = rig_mapping(device)
    d['rate_hz'] = RIG_TEST_RATE_HZ
    path = tmp_path / 'rig_emulated_step.yaml'
    path.write_text(yaml.safe_dump(d))
    assert cli.main(['run', str(path), '--out', str(out), '--quiet',
                     '--domain-id', str(domain_id)]) == 0
    m = json.loads((out / 'metrics.json').read_text())
    traj = np.genfromtxt(out / 'trajectory.csv', delimiter=',', names=True)
    assert traj.size == 8 * RIG_TEST_RATE_HZ
    # the control issue's bounds: 2 % band within 6 s, overshoot below 5 %, |u| <= 2.5 V
    assert m['pitch']['settling_time'] < 6.0
    assert m['pitch']['overshoot_pct'] < 5.0
    assert np.nanmax(np.abs([traj['u1_applied'], traj['u2_applied']])) <= 2.5
    # zeroed at rest: the emulated encoder's 517-count offset is gone before sample 0
    assert abs(traj['pitch_meas'][0]) <= 2 * np.pi / 4096
    assert abs(traj['pitch_meas'][-1] - 0.2) < 0.004
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['backend'] == 'bridge'


@pytest.mark.parametrize('device', DEVICES)
def test_watchdog_zeroes_the_rig_after_its_timeout_and_latches_until_reset(
        tmp_path, domain_id, device):
    scn = rig(device, locked='yaw')
    timeout = scn.safety_config().watchdog_timeout
    sent = []                               # (k, publish time ns)
    silent = range(1500, 2000)              # the controller is gone for 0.5 s

    def policy(k, t, y):
        if k in silent:
            return None
        sent.append((k, time.time_ns()))
        return (1.0, 0.2)

    with Graph(tmp_path, domain_id) as g:
        driver = bridge_graph(g, scn, tmp_path / 'rig.pty', policy, 3200)
        client = driver.create_client(Trigger, 'reset_faults')
        g.spin_until(lambda: len(driver.measurements) >= 2300, 30.0)
        reset_k = len(driver.measurements)
        fut = client.call_async(Trigger.Request())
        g.spin_until(lambda: fut.done(), 10.0)
        assert fut.result().success
        g.spin_until(lambda: driver.done, 30.0)
        g.spin_for(0.2)
        assert g.procs[1].poll() is None    # the bridge is alive and well
    # stamp, u1, u2 (what the device applied); float stamps are good to a microsecond here
    applied = np.array(driver.applied)
    stamps = np.array([m[0] for m in driver.measurements], dtype=float)
    last_ns = max(t for k, t in sent if k < silent.start)
    after = applied[applied[:, 0] > last_ns]
    first_zero = after[after[:, 1] == 0.0][0, 0]
    delay = (first_zero - last_ns) * 1e-9
    print(f'watchdog: 0 V applied {delay * 1e3:.2f} ms after the last command was sent '
          f'(timeout {timeout * 1e3:.0f} ms, period {PERIOD * 1e3:.0f} ms)')
    # Not before the timeout, and while the controller is still silent: the watchdog zeroed
    # the rig, nothing that came later. How soon after the timeout (within one period) is the
    # supervisor's logic, tested on a driven clock in
    # src/trms_bridge/test/test_watchdog_bounds.py; here the wall clock adds the command's
    # transport and the machine's stalls (48 ms once, on a noisy virtual machine).
    faults = [(v, msg) for v, lvl, msg in diag_values(driver) if lvl == 2][:1]
    assert timeout - 2 * PERIOD < delay, (delay, faults)   # what faulted, if another fault did
    assert first_zero < stamps[silent.stop], delay
    # commands are back from sample 2000 on, but the fault is latched until the reset
    back = stamps[2000]
    reset_at = stamps[reset_k]
    latched = applied[(applied[:, 0] > back + 0.05e9) & (applied[:, 0] < reset_at)]
    assert latched.size and np.all(latched[:, 1:] == 0.0)
    resumed = applied[(applied[:, 0] > reset_at + 0.1e9) & (applied[:, 0] < stamps[3100])]
    assert resumed.size and np.allclose(resumed[:, 1:], [1.0, 0.2])
    before = applied[(applied[:, 0] > stamps[100]) & (applied[:, 0] < last_ns)]
    assert np.allclose(before[:, 1:], [1.0, 0.2])
    levels = [(v['watchdog'], lvl) for v, lvl, _ in diag_values(driver)]
    assert ('True', 2) in levels            # the fault was reported as an error


@pytest.mark.parametrize('device', DEVICES)
def test_a_vanished_port_is_a_fault_and_the_bridge_reconnects(tmp_path, domain_id, device):
    scn = rig(device, locked='yaw')
    link = tmp_path / 'rig.pty'
    with Graph(tmp_path, domain_id) as g:
        driver = bridge_graph(g, scn, link, lambda k, t, y: (0.5, 0.0), 10**6)
        bridge = g.procs[1]
        g.spin_until(lambda: len(driver.measurements) >= 500, 30.0)
        g.procs[0].stop()                   # the emulator goes: the port vanishes
        assert not link.exists()
        lost_at = len(driver.measurements)
        g.spin_for(2.0)
        assert bridge.poll() is None        # a reported fault, not a crash
        assert len(driver.measurements) - lost_at < 50
        assert any('port lost' in msg and lvl == 2 for _, lvl, msg in diag_values(driver))
        g.add_process('emulator2', 'trms_bridge.emulator', emulator_args(scn, str(link)))
        g.wait_for_path(link, 'emulator2')
        back = len(driver.measurements)
        g.spin_until(lambda: len(driver.measurements) >= back + 1500, 30.0,
                     allow_exit=('emulator',))
        assert bridge.poll() is None
    values = [v for v, _, _ in diag_values(driver)]
    assert values[-1]['connected'] == 'True' and values[-1]['connections'] == '2'
    # the watchdog tripped while the port was gone and stays latched: 0 V after reconnecting
    applied = np.array(driver.applied)
    assert np.all(applied[-500:, 1:] == 0.0)
    assert values[-1]['watchdog'] == 'True'
