"""Node parameters as a user meets them: through the parameter services (describe, set), and
from their one declaration (the documented YAML, the node's declarations and the scenario's
keys agree). Nodes are built in the test's process."""
import math

import pytest
import rclpy
import yaml
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.signals import SignalHandlerOptions

from trms_analysis.recorder_node import RecorderNode
from trms_bringup.container import NODES, node_class, node_parameters
from trms_bringup.graph_spec import (bridge_node_params, controller_node_params,
                                     estimator_node_params, plant_node_params)
from trms_bringup.scenario import load_scenario, scenario_from_mapping, scenario_mapping
from trms_common.config import ConfigError, config_dir
from trms_common.ros_executor import teardown_nodes
from trms_common.parameters import document, scenario_keys
from trms_control.controller_node import ControllerNode
from trms_control.node_parameters import SCENARIO_KEYS as CONTROLLER_KEYS
from trms_control.params import controller_config
from trms_control.reference_node import ReferenceNode
from trms_estimation.estimator_node import EstimatorNode
from trms_estimation.node_parameters import SCENARIO_KEYS as ESTIMATOR_KEYS
from trms_plant.node_parameters import PLANT_PARAMETERS, PLANT_YAML_HEADER
from trms_plant.params import PlantConfig
from trms_plant.plant_node import PlantNode, plant_config_from_params

pytestmark = pytest.mark.graph


@pytest.fixture
def ctx(domain_id):
    c = Context()
    rclpy.init(context=c, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    yield c, nodes
    for n in nodes:
        if hasattr(n, 'close'):
            n.close()
    teardown_nodes(None, nodes, c)


def build(ctx, cls, tmp_path, **params):
    c, nodes = ctx
    if cls is RecorderNode:
        params.setdefault('bag', str(tmp_path / 'bag'))
    node = cls(context=c, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    nodes.append(node)
    return node


@pytest.mark.parametrize('cls, change', [
    (EstimatorNode, Parameter('source', value='ured')),
    (ControllerNode, Parameter('source', value='observer')),
    (PlantNode, Parameter('fidelity', value='full')),
    (ReferenceNode, Parameter('rate_hz', value=500.0)),
    (RecorderNode, Parameter('flush_period', value=0.2)),
])
def test_a_start_up_parameter_is_read_only_and_refused_live_with_the_reason(cls, change, ctx,
                                                                            tmp_path):
    node = build(ctx, cls, tmp_path)
    before = node.get_parameter(change.name).value
    assert node.describe_parameter(change.name).read_only
    result = node.set_parameters([change])[0]
    assert not result.successful
    assert change.name in result.reason and 'read-only' in result.reason
    assert node.get_parameter(change.name).value == before


RCLPY_OWN = {'use_sim_time', 'start_type_description_service'}


def declared_by(node) -> set:
    return {n for n in node.list_parameters([], 0).names} - RCLPY_OWN


def call(executor, future, timeout=5.0):
    executor.spin_until_future_complete(future, timeout_sec=timeout)
    assert future.done(), 'no answer from the parameter service'
    return future.result()


def test_parameter_services_describe_a_gain_and_set_an_estimator_gain_live(ctx, tmp_path):
    c, nodes = ctx
    controller = build(ctx, ControllerNode, tmp_path)
    estimator = build(ctx, EstimatorNode, tmp_path, source='observer')
    user = rclpy.create_node('user', context=c)
    nodes.append(user)
    executor = SingleThreadedExecutor(context=c)
    for n in (controller, estimator, user):
        executor.add_node(n)
    to_controller = AsyncParameterClient(user, '/trms/controller')
    to_estimator = AsyncParameterClient(user, '/trms/estimator')
    assert to_controller.wait_for_services(5.0) and to_estimator.wait_for_services(5.0)

    # describe: what the gain is, its bounds, that it is live; a start-up one is read-only
    d_eta, d_rate, d_law = call(executor, to_controller.describe_parameters(
        ['ismc.pitch.eta', 'rate_hz', 'law'])).descriptors
    assert 'ismc gain eta' in d_eta.description and d_eta.additional_constraints == '>= 0'
    assert not d_eta.read_only
    assert d_rate.read_only and d_rate.description.endswith('[Hz]')
    assert (d_rate.floating_point_range[0].from_value,
            d_rate.floating_point_range[0].to_value) == (1.0, 20000.0)
    assert 'ismc' in d_law.additional_constraints and not d_law.read_only

    # set an estimator gain: accepted, and the observer runs with it from the next estimate
    lam0 = estimator.core.observer.lam          # config/estimation.yaml's
    assert lam0[0] != 35.0
    (ok,) = call(executor, to_estimator.set_parameters(
        [Parameter('observer.pitch.lambda', value=35.0)])).results
    assert ok.successful, ok.reason
    assert estimator.core.observer.lam == (35.0, lam0[1])
    # an invalid one is refused with the reason, and nothing changes
    (bad,) = call(executor, to_estimator.set_parameters(
        [Parameter('observer.pitch.lambda', value=-5.0)])).results
    assert not bad.successful
    assert bad.reason == 'observer.pitch.lambda: expected > 0, got -5.0'
    assert estimator.core.observer.lam == (35.0, lam0[1])
    assert estimator.get_parameter('observer.pitch.lambda').value == 35.0
    # a gain out of its range on the controller, likewise
    (bad,) = call(executor, to_controller.set_parameters(
        [Parameter('ismc.yaw.eta', value=-1.0)])).results
    assert not bad.successful and bad.reason.startswith('ismc.yaw.eta: expected >= 0')


def test_the_documented_yaml_the_node_and_the_scenario_agree_on_the_plant(ctx, tmp_path):
    # 1. the documented YAML is the declaration's
    text = (config_dir('trms_plant') / 'plant.yaml').read_text()
    assert text == document(PLANT_PARAMETERS, '/trms/plant', PLANT_YAML_HEADER), \
        'config/plant.yaml is stale: ./trms params plant > config/plant.yaml'
    documented = yaml.safe_load(text)['/trms/plant']['ros__parameters']
    # 2. the node declares exactly those, with those defaults and descriptors
    node = build(ctx, PlantNode, tmp_path)
    assert declared_by(node) == set(documented)
    for p in PLANT_PARAMETERS:
        assert node.get_parameter(p.name).value == documented[p.name]
        d = node.describe_parameter(p.name)
        assert d.read_only == (not p.live) and d.description == p.text()
    # 3. a scenario's plant block accepts exactly the declared plant keys, and a scenario that
    # sets every one of them reaches the node's parameters and back to the same plant
    assert set(scenario_keys(PLANT_PARAMETERS, 'plant')) == {
        p.name for p in PLANT_PARAMETERS if 'plant' in p.scenario}
    every = {'parameter_set': 'feedback_33_949', 'fidelity': 'full',
             'perturbation': {'I1': 0.1, 'Kc': -0.2}, 'perturbation_random': 0.05,
             'u_max': 2.0, 'pitch_stops': [-1.0, 1.0], 'yaw_stops': [-2.5, 2.5],
             'counts_per_turn': 2048, 'noise_std': 1e-4,
             'disturbances': [{'channel': 'd3a', 'kind': 'impulse', 'amplitude': 0.2,
                               't0': 5.0}],
             'locked': 'yaw', 'coulomb_velocity': 2e-3, 'substeps': 2,
             'initial_state': [0.1, 0, 0, 0, 0, 0], 'dead_zone': [0.1, 0.05],
             'voltage_offset': [0.02, -0.01], 'encoder_offset': [0.01, 0.0], 'input_delay': 2}
    assert set(every) == set(scenario_keys(PLANT_PARAMETERS, 'plant'))
    scn = load_scenario('case43_step')
    scn.plant = every
    params = plant_node_params(scn)
    assert set(params) <= set(documented)
    assert plant_config_from_params(dict(documented, **params)) == PlantConfig.from_mapping(every)
    with pytest.raises(Exception, match='unknown key'):
        PlantConfig.from_mapping({'u_maxx': 2.0})


def test_every_node_declares_what_trms_params_documents(ctx, tmp_path):
    for name in NODES:
        if name in ('replay', 'bridge'):
            continue            # a replay needs a bag, a bridge a port: declared like the rest
        node = build(ctx, node_class(name), tmp_path)
        table = node_parameters(name)
        assert declared_by(node) == {p.name for p in table}
        for p in table:
            assert node.describe_parameter(p.name).read_only == (not p.live), p.name


def test_the_bridge_takes_the_scenario_s_bridge_keys():
    scn = load_scenario('rig_emulated_step')
    params = bridge_node_params(scn, '/dev/null')
    declared = {p.name for p in node_parameters('bridge')}
    assert set(params) <= declared
    assert params['zero_at_start'] is True and params['zero_samples'] == 300


def test_a_scenario_s_faults_reach_the_emulator_and_need_one():
    from trms_bringup.graph_spec import emulator_args
    d = scenario_mapping(load_scenario('rig_emulated_step'))
    d['faults'] = [{'kind': 'stall', 't0': 2.0, 'duration': 0.1, 'direction': 'to_device'}]
    args = emulator_args(scenario_from_mapping(d), '/tmp/link')
    assert yaml.safe_load(args[args.index('--faults') + 1]) == d['faults']
    d['faults'] = [{'kind': 'stall', 't0': 2.0}]
    with pytest.raises(ConfigError, match=r'faults\[0\]\.duration'):
        scenario_from_mapping(d)
    plant_only = scenario_mapping(load_scenario('case43_step'))
    plant_only['faults'] = [{'kind': 'reset', 't0': 1.0}]
    with pytest.raises(ConfigError, match='reset need a link and a device'):
        scenario_from_mapping(plant_only)
    real = scenario_mapping(load_scenario('rig_emulated_step'))
    real['bridge'] = {k: v for k, v in real['bridge'].items() if k != 'emulator'}
    real['bridge']['port'] = '/dev/ttyACM0'
    real['faults'] = [{'kind': 'encoder_glitch', 't0': 1.0}]
    with pytest.raises(ConfigError, match='injected by the device emulator'):
        scenario_from_mapping(real)


def test_a_simulated_plant_takes_the_encoders_faults_in_its_node_as_in_process(ctx, tmp_path):
    """An encoder glitch and a stuck encoder of a scenario reach the plant node (its
    ``faults`` parameter) and the in-process engine alike: the same readings, sample by
    sample, from the same seed and voltages."""
    from trms_engines.engine import Engine
    from trms_bringup.scenario import scenario_from_mapping, scenario_mapping
    d = scenario_mapping(load_scenario('case43_step'))
    # moving, so that a stuck reading shows: pitch at 1 rad/s, yaw at 2 rad/s
    d['plant'] = dict(d.get('plant') or {}, noise_std=1e-4,
                      initial_state=[0.0, 1.0, 0.0, 2.0, 0.0, 0.0])
    d['faults'] = [{'kind': 'encoder_glitch', 't0': 0.005, 'axis': 'yaw', 'counts': 400},
                   {'kind': 'encoder_stuck', 't0': 0.010, 'duration': 0.004, 'axis': 'pitch'}]
    scn = scenario_from_mapping(d)
    node = build(ctx, PlantNode, tmp_path, **plant_node_params(scn))
    engine = Engine(scn.config)
    engine.reset()
    ys_node, ys_engine = [node.y], [engine.plant.measure()]
    for k in range(20):
        node.step((1.0, 1.0))
        ys_node.append(node.y)
        engine.plant.step(k * 1e-3, 1e-3, 1.0, 1.0)
        ys_engine.append(engine.plant.measure())
    assert ys_node == ys_engine
    step = 2 * math.pi / 4096
    yaw = [y[1] for y in ys_node]
    jumps = [k for k in range(1, len(yaw)) if abs(yaw[k] - yaw[k - 1]) > 100 * step]
    assert jumps == [5, 6]                  # read 400 counts off at 5 ms, and back at 6 ms
    assert abs(yaw[5] - yaw[4] - 400 * step) < 5 * step
    pitch = [y[0] for y in ys_node]
    assert pitch[10:14] == [pitch[10]] * 4 and pitch[14] != pitch[10]   # 4 ms stuck


def test_a_scenario_s_controller_and_estimator_blocks_reach_their_nodes_as_in_process(
        ctx, tmp_path):
    """Every key of the two blocks, given by a scenario, makes the node's core the in-process
    run's (one declaration each: trms_control / trms_estimation node_parameters)."""
    every_c = {'law': 'tsmc', 'decoupling': 'disturbance', 'model_fidelity': 'full',
               'parameter_set': 'feedback_33_949', 'u_max': 2.2, 'bumpless_tau': 0.3,
               'dead_zone': [0.1, 0.05], 'voltage_offset': [0.02, -0.01], 'source': 'observer',
               'gains': {'ismc': {'yaw': {'eta': 2.5}}}}
    every_e = {'source': 'observer', 'parameter_set': 'feedback_33_949',
               'model_fidelity': 'full', 'dead_zone': [0.1, 0.05],
               'voltage_offset': [0.02, -0.01], 'observer': {'yaw': {'lambda': 6.0}},
               'ured': {'pitch': {'k2': 3.0}}}
    assert set(every_c) == set(CONTROLLER_KEYS) and set(every_e) == set(ESTIMATOR_KEYS)
    base = scenario_mapping(load_scenario('case43_step'))
    scn = scenario_from_mapping(dict(base, controller=every_c, estimator=every_e))
    for cls, params, config in ((ControllerNode, controller_node_params(scn),
                                 scn.controller_config()),
                                (EstimatorNode, estimator_node_params(scn),
                                 scn.estimator_config())):
        node = build(ctx, cls, tmp_path, **params)
        assert node.core.config == config, cls.__name__
    # the plant's clamp is the controller's unless its block says otherwise
    scn = scenario_from_mapping(dict(base, plant={'u_max': 1.5}, controller={'law': 'ismc'},
                                     estimator={}))
    assert controller_node_params(scn)['u_max'] == 1.5 == scn.controller_config().u_max
    with pytest.raises(ConfigError, match=r'controller.dead_zone\[1\]: .* got -0.1'):
        controller_config({'dead_zone': [0.1, -0.1]})
