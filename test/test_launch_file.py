"""The ROS launch file builds the same graph as trms run (checked against stand-ins for the
launch packages, which this environment does not have)."""
import importlib.util
import sys
import types
from pathlib import Path

import pytest
import yaml

from trms_bringup.processes import DDS_PROFILE_VAR, dds_profile
from trms_bringup.scenario import IN_PROCESS_START_DELAY_S, graph_nodes, load_scenario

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
          layout='isolated'):
    return opaque.kwargs['function']({'scenario': scenario, 'law': law, 'mode': mode,
                                      'layout': layout})


@pytest.mark.parametrize('scenario, law, mode', [('case41_step_disturbance', '', 'lockstep'),
                                                 ('case42_sine', 'tsmc', 'realtime')])
def test_launch_file_starts_the_graph_of_trms_run(launch_module, scenario, law, mode):
    items = launch_module.generate_launch_description()
    args = {i.args[0]: i.kwargs['default_value'] for i in items if 'default_value' in i.kwargs}
    assert set(args) == {'scenario', 'law', 'mode', 'layout'}
    assert args['layout'] == 'container'
    opaque = [i for i in items if 'function' in i.kwargs][0]
    nodes = graph(opaque, scenario, law, mode)
    expected = graph_nodes(load_scenario(scenario, law=law or None), mode)
    assert [(n.kwargs['package'], n.kwargs['executable'], n.kwargs['name']) for n in nodes] == [
        (s.package, s.executable, s.name) for s in expected]
    assert [n.kwargs['parameters'] for n in nodes] == [[s.params] for s in expected]
    assert all(n.kwargs['namespace'] == 'trms' for n in nodes)


def test_launch_file_container_is_one_node_action_with_every_nodes_section(launch_module):
    opaque = [i for i in launch_module.generate_launch_description() if 'function' in i.kwargs][0]
    (action,) = graph(opaque, layout='container')
    expected = graph_nodes(load_scenario('case41_step_disturbance'), 'lockstep')
    assert (action.kwargs['package'], action.kwargs['executable']) == ('trms_bringup',
                                                                       'trms_container')
    assert action.kwargs['arguments'] == [s.name for s in expected]
    assert 'name' not in action.kwargs and 'namespace' not in action.kwargs
    (path,) = action.kwargs['parameters']
    # The container's params: every node's section, and sample 0 after the in-process delay
    # (every reader the plant's gate counts is in the container).
    plant = dict(expected[0].params, start_delay=IN_PROCESS_START_DELAY_S)
    assert yaml.safe_load(Path(path).read_text()) == {
        s.fqn: {'ros__parameters': plant if s.name == 'plant' else s.params} for s in expected}


def test_launch_file_gives_the_nodes_the_dds_profile_unless_one_is_set(launch_module, monkeypatch):
    opaque = [i for i in launch_module.generate_launch_description() if 'function' in i.kwargs][0]
    run = lambda: graph(opaque) + graph(opaque, layout='container')  # noqa: E731
    monkeypatch.delenv(DDS_PROFILE_VAR, raising=False)
    assert all(n.kwargs['additional_env'] == {DDS_PROFILE_VAR: str(dds_profile())}
               for n in run())
    monkeypatch.setenv(DDS_PROFILE_VAR, '/lab/own.xml')      # the lab's own: left alone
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
