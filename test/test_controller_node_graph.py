"""Plant, reference and controller nodes as processes in lockstep; parameters set live."""
import copy

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from sensor_msgs.msg import JointState

from trms_analysis import metrics as M
from trms_bringup.driver_node import Observer
from trms_bringup.graph_launch import Graph
from trms_bringup.graph_spec import (controller_node_params, plant_node_params,
                                     reference_node_params)
from trms_bringup.scenario import load_scenario, scenario_from_mapping
from trms_common.config import load_yaml

pytestmark = pytest.mark.graph
# Plant and reference end at the scenario's end (exit 0), possibly before the observer in
# this process has taken the last samples.
DONE_BY_THEMSELVES = ('plant', 'reference')


def start_graph(g, scn, samples, topics=None):
    """The graph, and an observer in this process that sees every sample from sample 0.

    The plant's gate sees the observer's readers from the writers' side; on a loaded machine
    the readers' side matched the writers seconds later (discovery is asymmetric), and sample 0
    had gone. So the gate also waits for a second command writer, which this process creates
    only once the observer's readers have matched the plant's writers (it never publishes);
    the plant is told to expect two (``command_writers``), or it would stop on the second.
    """
    obs = g.node(Observer, samples, topics=topics)
    # /clock: the reference's trigger and the sim-time clocks of reference and controller
    plant = plant_node_params(scn, start_clock_peers=3, start_state_peers=1,
                              start_command_peers=2, command_writers=2,
                              duration=samples / scn.rate_hz)
    g.add('plant', 'trms_plant.plant_node', '/trms/plant', plant)
    g.add('reference', 'trms_control.reference_node', '/trms/reference',
          reference_node_params(scn))
    g.add('controller', 'trms_control.controller_node', '/trms/controller',
          controller_node_params(scn))
    published = [f'/trms/{t}' for t in topics or Observer.TOPICS if t != 'state/estimate']
    readers = [s for s in obs.subscriptions if s.topic_name in published]
    assert len(readers) == len(published)
    g.spin_until(lambda: all(s.get_publisher_count() >= 1 for s in readers), 60.0)
    obs.go = obs.create_publisher(JointState, 'command', 10)
    return obs


def call(g, node, srv_type, name, request, timeout=10.0):
    client = node.create_client(srv_type, name)
    assert client.wait_for_service(timeout_sec=timeout)
    future = client.call_async(request)
    g.spin_until(future.done, timeout, allow_exit=DONE_BY_THEMSELVES)
    return future.result()


def set_law(g, node, value):
    req = SetParameters.Request()
    req.parameters = [Parameter(name='law', value=ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value=value))]
    return call(g, node, SetParameters, '/trms/controller/set_parameters', req).results[0]


def get_law(g, node):
    req = GetParameters.Request(names=['law'])
    return call(g, node, GetParameters, '/trms/controller/get_parameters', req).values[0]


def test_controller_node_tracks_a_step_and_refuses_a_bad_law(tmp_path, domain_id):
    d = copy.deepcopy(load_yaml(load_scenario('case43_step').path))
    d['duration'] = 7.0
    scn = scenario_from_mapping(d)
    n = scn.steps
    with Graph(tmp_path, domain_id) as g:
        # what the test looks at only: a loaded machine's observer lost samples of five topics
        obs = start_graph(g, scn, n, topics=('measurement', 'state/truth', 'command'))
        g.spin_until(lambda: len(obs.measurements) >= 1500, 60.0, allow_exit=DONE_BY_THEMSELVES)
        refused = set_law(g, obs, 'lqr')
        assert not refused.successful and 'lqr' in refused.reason
        refused = set_law(g, obs, 'pid')        # a refused law: the reason comes with it
        assert not refused.successful and 'pid is not offered' in refused.reason
        assert get_law(g, obs).string_value == 'ismc'
        bad_gain = SetParameters.Request(parameters=[Parameter(
            name='ismc.pitch.eta', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                        double_value=-3.0))])
        res = call(g, obs, SetParameters, '/trms/controller/set_parameters', bad_gain)
        assert not res.results[0].successful and 'eta' in res.results[0].reason
        g.spin_until(lambda: obs.done, 120.0, allow_exit=DONE_BY_THEMSELVES)
        g.wait_exit('plant', 5.0)
        g.spin_for(0.2)
        codes = g.stop()
    assert codes == {'plant': 0, 'reference': 0, 'controller': 0}
    stamps = [m[0] for m in obs.measurements]
    assert stamps == [k * 1_000_000 for k in range(n)]
    assert [c[0] for c in obs.commands] == stamps     # every sample answered, in order
    truth = np.array(obs.truth)
    t = truth[:, 0] * 1e-9
    for axis, amp in ((0, 0.2), (1, 0.5)):
        m = M.step_metrics(t, truth[:, 1 + 2 * axis], 1.0, 0.0, amp)
        assert m['settling_time'] <= 6.0 and m['overshoot_pct'] < 5.0, (axis, m)
    assert np.max(np.abs(np.array(obs.commands)[:, 1:])) <= 2.5      # the law's clamp
    diags = obs.diagnostics.get('trms/controller')
    assert diags and {kv.key: kv.value for kv in diags[-1].values}['law'] == 'ismc'


def test_live_law_switch_through_the_parameter_service_is_bumpless(tmp_path, domain_id):
    d = copy.deepcopy(load_yaml(load_scenario('case43_step').path))
    # Long enough that the switch comes mid-run although this process's observer takes the
    # samples more slowly than the graph makes them (a loaded machine: half as fast).
    d['duration'] = 12.0
    scn = scenario_from_mapping(d)
    with Graph(tmp_path, domain_id) as g:
        # what the test looks at only: a loaded machine's observer lost samples of six topics
        obs = start_graph(g, scn, scn.steps, topics=('measurement', 'command'))
        g.spin_until(lambda: len(obs.measurements) >= 200, 60.0, allow_exit=DONE_BY_THEMSELVES)
        assert set_law(g, obs, 'tsmc').successful
        g.spin_until(lambda: obs.done, 120.0, allow_exit=DONE_BY_THEMSELVES)
        g.wait_exit('plant', 5.0)
        g.spin_for(0.2)
        codes = g.stop()
    assert codes == {'plant': 0, 'reference': 0, 'controller': 0}
    diags = obs.diagnostics['trms/controller']
    assert {kv.key: kv.value for kv in diags[-1].values}['law'] == 'tsmc'
    u = np.array(obs.commands)[:, 1:]
    assert np.max(np.abs(np.diff(u, axis=0))) < 0.1   # no bump anywhere, the switch included
