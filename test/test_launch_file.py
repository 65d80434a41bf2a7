"""The ROS launch file builds the same graph as trms run (checked against stand-ins for the
launch packages, which this environment does not have)."""
import importlib.util
import sys
import types
from pathlib import Path

import pytest
import yaml

from trms_bringup.processes import DDS_PROFILE_VAR, DISCOVERY_VAR, dds_profile
from trms_bringup.graph_spec import IN_PROCESS_START_DELAY_S, graph_nodes, graph_processes
from trms_bringup.scenario import load_scenario

LAUNCH = Path(__file__).resolve().parents[1] / 'src' / 'trms_bringup' / 'launch' / 'trms.launch.py'


class _Record:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _Config:
    values = {}

    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


@pytest.fixture
def launch_module(monkeypatch):
    mods = {'launch': types.ModuleType('launch'),
            'launch.actions': types.ModuleType('launch.actions'),
            'launch.substitutions': types.ModuleType('launch.substitutions'),
            'launch_ros': types.ModuleType('launch_ros'),
            'launch_ros.actions': types.ModuleType('launch_ros.actions')}
    mods['launch'].LaunchDescription = lambda items: list(items)
    mods['launch.actions'].DeclareLaunchArgument = _Record
    mods['launch.actions'].OpaqueFunction = _Record
    mods['launch.actions'].ExecuteProcess = _Record
    mods['launch.substitutions'].LaunchConfiguration = _Config
    mods['launch_ros.actions'].Node = _Record
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location('trms_launch', LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def graph(opaque, scenario='case41_step_disturbance', law='', mode='lockstep',
          layout='isolated', bag='none', compress='none', live='0', max_bag_size='0',
          max_bag_duration='0'):
    return opaque.kwargs['function']({'scenario': scenario, 'law': law, 'mode': mode,
                                      'layout': layout, 'bag': bag, 'compress': compress,
                                      'live': live, 'max_bag_size': max_bag_size,
                                      'max_bag_duration': max_bag_duration})


@pytest.mark.parametrize('scenario, law, mode', [('case41_step_disturbance', '', 'lockstep'),
                                                 ('case42_sine', 'tsmc', 'realtime')])
def test_launch_file_starts_the_graph_of_trms_run(launch_module, scenario, law, mode, tmp_path):
    items = launch_module.generate_launch_description()
    args = {i.args[0]: i.kwargs['default_value'] for i in items if 'default_value' in i.kwargs}
    assert set(args) == {'scenario', 'law', 'mode', 'layout', 'bag', 'compress', 'live',
                         'max_bag_size', 'max_bag_duration'}
    assert args['layout'] == 'container' and args['bag'] == ''
    opaque = [i for i in items if 'function' in i.kwargs][0]
    bag = tmp_path / 'bag'
    nodes = graph(opaque, scenario, law, mode, bag=str(bag))
    expected = graph_nodes(load_scenario(scenario, law=law or None), mode, bag=str(bag))
    assert expected[0].name == 'recorder'
    assert [(n.kwargs['package'], n.kwargs['executable'], n.kwargs['name']) for n in nodes] == [
        (s.package, s.executable, s.name) for s in expected]
    assert [n.kwargs['parameters'] for n in nodes] == [[s.params] for s in expected]
    assert all(n.kwargs['namespace'] == 'trms' for n in nodes)


def test_launch_file_container_is_one_node_action_with_every_nodes_section(launch_module,
                                                                           tmp_path):
    opaque = [i for i in launch_module.generate_launch_description() if 'function' in i.kwargs][0]
    bag = str(tmp_path / 'bag')
    (action,) = graph(opaque, layout='container', bag=bag)
    # What trms run starts for the same scenario (graph_launch.run_scenario_graph, recording).
    (proc,) = graph_processes(graph_nodes(load_scenario('case41_step_disturbance'), 'lockstep',
                                          bag=bag), 'container')
    assert (action.kwargs['package'], action.kwargs['executable']) == ('trms_bringup',
                                                                       'trms_container')
    assert action.kwargs['arguments'] == proc.args == ['recorder', 'plant', 'reference',
                                                       'controller']
    assert 'name' not in action.kwargs and 'namespace' not in action.kwargs
    (path,) = action.kwargs['parameters']
    assert yaml.safe_load(Path(path).read_text()) == proc.params()
    # Sample 0 after the in-process delay: every reader the plant's gate counts is inside.
    assert proc.params()['/trms/plant']['ros__parameters']['start_delay'] == \
        IN_PROCESS_START_DELAY_S


def test_launch_file_records_into_a_new_run_folder_unless_told_not_to(launch_module, tmp_path,
                                                                      monkeypatch):
    monkeypatch.chdir(tmp_path)
    opaque = [i for i in launch_module.generate_launch_description() if 'function' in i.kwargs][0]
    nodes = graph(opaque, bag='')
    assert nodes[0].kwargs['name'] == 'recorder'
    bag = Path(nodes[0].kwargs['parameters'][0]['bag'])
    assert bag.name == 'bag' and bag.parent.parent == tmp_path / 'runs'
    assert bag.parent.name.endswith('-launch-case41_step_disturbance') and not bag.exists()
    names = [n.kwargs['name'] for n in graph(opaque, bag='none')]
    assert names == ['plant', 'reference', 'controller']
    # a split bag, as trms run --max-bag-size / --max-bag-duration
    rec = graph(opaque, bag=str(tmp_path / 'b'), max_bag_duration='300')[0].kwargs
    assert rec['parameters'][0]['max_bag_duration'] == 300.0
    assert 'max_bag_size' not in rec['parameters'][0]        # not given: the recorder's default


def test_launch_file_gives_the_nodes_the_dds_profile_unless_one_is_set(launch_module, monkeypatch):
    """The project's Fast DDS profile and discovery on this machine only, unless the shell
    set either (the lab's own choice is left alone)."""
    opaque = [i for i in launch_module.generate_launch_description() if 'function' in i.kwargs][0]
    run = lambda: graph(opaque) + graph(opaque, layout='container')  # noqa: E731
    monkeypatch.delenv(DDS_PROFILE_VAR, raising=False)
    monkeypatch.delenv(DISCOVERY_VAR, raising=False)
    assert all(n.kwargs['additional_env'] == {DDS_PROFILE_VAR: str(dds_profile()),
                                              DISCOVERY_VAR: 'LOCALHOST'} for n in run())
    monkeypatch.setenv(DDS_PROFILE_VAR, '/lab/own.xml')
    monkeypatch.setenv(DISCOVERY_VAR, 'SUBNET')
    assert all(n.kwargs['additional_env'] == {} for n in run())


def test_launch_file_starts_the_emulated_rig_like_trms_run(launch_module):
    items = launch_module.generate_launch_description()
    opaque = [i for i in items if 'function' in i.kwargs][0]
    actions = graph(opaque, 'rig_emulated_step')
    emulator, nodes = actions[0], actions[1:]
    scn = load_scenario('rig_emulated_step')
    cmd = emulator.kwargs['cmd']
    assert cmd[:4] == ['ros2', 'run', 'trms_bridge', 'device_emulator']
    link = cmd[cmd.index('--link') + 1]
    expected = graph_nodes(scn, 'realtime')
    assert [n.kwargs['name'] for n in nodes] == [s.name for s in expected]
    bridge = next(n for n in nodes if n.kwargs['name'] == 'bridge')
    assert bridge.kwargs['parameters'][0]['port'] == link
