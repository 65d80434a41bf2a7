"""Launch a TRMS scenario on a ROS 2 Jazzy install: ``ros2 launch trms_bringup trms.launch.py``.

Arguments: ``scenario`` (a name under config/scenarios or a YAML path; default: case 4.1),
``law`` (override), ``mode`` (lockstep or realtime; a scenario with a ``bridge:`` block always
runs in realtime, and with ``port: emulator`` the device emulator is started too), ``layout``
(``container``, the default: the control nodes in one ``trms_container`` process, started by
one ``Node`` action with a params file holding every node's section; ``isolated``: a ``Node``
action per node). Measured on a 2-core machine (docs/performance.md): the container keeps 1 kHz
realtime with 99.9 % of commands on time (p99 0.2 ms) in 0.44-0.46 core, and the rig path
99.7-99.9 %, and steps lockstep at 3.7-4.8x real time; isolated, 99.7 % in 0.9-1.1 cores, the
rig path 51-93 %, and 1.2x. The nodes and their parameters come
from ``trms_bringup.graph_spec``'s ``graph_nodes`` and ``graph_processes``, the functions
``trms run`` uses, so a launch and a ``trms run`` of one scenario start the same graph,
recorder included: ``bag`` (default ``runs/<time>-launch-<scenario>/bag``; ``none``: no
recorder, for a graph recorded with ``ros2 bag record``).
"""
import os
import tempfile
import time
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from trms_bringup.processes import (DISCOVERY_DEFAULT, DISCOVERY_VAR, use_dds_profile,
                                    write_params_file)
from trms_bringup.graph_spec import emulator_args, graph_nodes, graph_processes
from trms_bringup.scenario import DEFAULT_SCENARIO, EMULATOR_LINK, load_scenario


def _graph(context, *args, **kwargs):
    law = LaunchConfiguration('law').perform(context) or None
    mode = LaunchConfiguration('mode').perform(context)
    scn = load_scenario(LaunchConfiguration('scenario').perform(context), law=law)
    if scn.on_rig and mode == 'lockstep':
        mode = 'realtime'               # a rig has its own clock
    # The recorder, as in trms run: into runs/<time>-launch-<scenario>/bag unless told
    # otherwise (bag:=none for no recorder: a graph recorded by ros2 bag record instead).
    bag = LaunchConfiguration('bag').perform(context)
    if bag == '':
        bag = str(Path('runs') / f'{time.strftime("%Y%m%d-%H%M%S")}-launch-{scn.name}' / 'bag')
    bag = None if bag == 'none' else str(Path(bag).resolve())
    actions = []
    if scn.emulated:
        # The device emulator is not a ROS node: started as a plain process, on the port the
        # bridge node is given (graph_nodes uses the same EMULATOR_LINK).
        actions.append(ExecuteProcess(
            cmd=['ros2', 'run', 'trms_bridge', 'device_emulator']
            + emulator_args(scn, EMULATOR_LINK), output='screen'))
    # The project's Fast DDS profile (config/fastdds.xml), unless one is set already.
    env = {DISCOVERY_VAR: DISCOVERY_DEFAULT}     # this machine only, unless the shell says
    use_dds_profile(env)
    env = {k: v for k, v in env.items() if k not in os.environ}
    compression = LaunchConfiguration('compress').perform(context) or 'none'
    live = int(LaunchConfiguration('live').perform(context) or 0) if bag else 0
    split = {'max_bag_size': int(LaunchConfiguration('max_bag_size').perform(context) or 0),
             'max_bag_duration': float(
                 LaunchConfiguration('max_bag_duration').perform(context) or 0)}
    split = {k: v for k, v in split.items() if v} or None     # none given: the defaults
    for proc in graph_processes(graph_nodes(scn, mode, bag=bag, compression=compression,
                                            live=live, split=split),
                                LaunchConfiguration('layout').perform(context)):
        if len(proc.nodes) == 1:
            spec = proc.nodes[0]
            actions.append(Node(package=spec.package, executable=spec.executable, name=spec.name,
                                namespace='trms', parameters=[spec.params], output='screen',
                                additional_env=env))
            continue
        # One process, one params file with a section per node (rcl gives each its own); no
        # name or namespace here, which would remap every node of the container.
        folder = Path(tempfile.mkdtemp(prefix='trms_launch_'))
        params = write_params_file(folder / f'{proc.name}.yaml', proc.params())
        actions.append(Node(package='trms_bringup', executable='trms_container',
                            arguments=proc.args, parameters=[str(params)], output='screen',
                            additional_env=env))
    return actions


def generate_launch_description():
    """The launch's arguments (scenario, law, mode, layout, bag, compress, max_bag_size,
    max_bag_duration, live) and the graph they build (the module's docstring)."""
    return LaunchDescription([
        DeclareLaunchArgument('scenario', default_value=DEFAULT_SCENARIO,
                              description='scenario name or YAML path'),
        DeclareLaunchArgument('law', default_value='', description='override the law'),
        DeclareLaunchArgument('mode', default_value='lockstep',
                              description='lockstep or realtime'),
        DeclareLaunchArgument('layout', default_value='container',
                              description='container (one process) or isolated'),
        DeclareLaunchArgument('bag', default_value='',
                              description='bag directory to record (default '
                                          'runs/<time>-launch-<scenario>/bag; none: no '
                                          'recorder)'),
        DeclareLaunchArgument('compress', default_value='none',
                              description="the bag's chunk compression: none, zstd or lz4"),
        DeclareLaunchArgument('max_bag_size', default_value='0',
                              description='split the bag: a new file once one holds this many '
                                          'bytes (0: no split)'),
        DeclareLaunchArgument('max_bag_duration', default_value='0',
                              description='split the bag: a new file once one spans this many '
                                          'seconds (0: no split)'),
        DeclareLaunchArgument('live', default_value='0',
                              description='serve the run to Foxglove on this port (the '
                                          'recorder serves it; 0: no live view)'),
        OpaqueFunction(function=_graph),
    ])
