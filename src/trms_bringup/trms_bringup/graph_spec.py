"""What a scenario's graph is: each node's parameters, the nodes and the processes that hold
them (the same for ``trms run``, the ROS launch file and the tests), from a loaded
:class:`~trms_bringup.scenario.Scenario` (no ROS import)."""
from __future__ import annotations

from dataclasses import dataclass, replace

import yaml

from trms_bridge.node_parameters import BRIDGE_PARAMETERS
from trms_common.config import ConfigError
from trms_common.parameters import by_name, scenario_params
from trms_common.sources import is_estimated
from trms_control.node_parameters import CONTROLLER_PARAMETERS
from trms_estimation.node_parameters import ESTIMATOR_PARAMETERS
from trms_plant.node_parameters import PLANT_PARAMETERS

from .scenario import EMULATOR_KEYS, EMULATOR_LINK, RT_PRIORITY, Scenario


def plant_node_params(scn: Scenario, mode: str = 'lockstep', **extra) -> dict:
    """Parameters of the plant node for this scenario (``ros__parameters`` content): the
    declared plant parameters (:mod:`trms_plant.node_parameters`) the scenario gives."""
    params = {'mode': mode}
    params.update(scenario_params(PLANT_PARAMETERS, scn.sections))
    if scn.faults:                  # the encoders' kinds alone (the scenario's check)
        params['faults'] = by_name(PLANT_PARAMETERS)['faults'].from_scenario(scn.faults)
    params.update(extra)
    return params


def bridge_node_params(scn: Scenario, port: str, **extra) -> dict:
    """Parameters of the bridge node: the port, the calibration, the safety limits (the
    declared bridge parameters, :mod:`trms_bridge.node_parameters`, the scenario gives)."""
    params = {'port': port}
    params.update(scenario_params(BRIDGE_PARAMETERS, scn.sections))
    table = by_name(BRIDGE_PARAMETERS)
    for axis, cal in (scn.bridge.get('calibration') or {}).items():
        for key, value in (cal or {}).items():
            params[f'{axis}_{key}'] = table[f'{axis}_{key}'].check(value)
    params.update(extra)
    return params


def set_device(scn: Scenario, device: str) -> None:
    """Set the device logic ``scn``'s emulated rig runs (``python``: the emulator's own;
    ``firmware``: the reference firmware's C core), in place; a ConfigError for a scenario
    without an emulated rig."""
    if not scn.emulated:
        raise ConfigError("device chooses an emulated rig's device logic; this scenario has "
                          'no emulated rig')
    scn.bridge['emulator'] = dict(scn.bridge.get('emulator') or {}, device=device)


def emulator_args(scn: Scenario, link: str) -> list:
    """Command-line arguments of the device emulator for this scenario: the scenario's plant
    block is the emulated rig."""
    e = dict(scn.bridge.get('emulator') or {})
    plant = dict(scn.plant)
    plant.pop('counts_per_turn', None)
    counts = scn.plant_config().sensor.device_counts
    args = ['--link', link, '--rate', str(int(scn.rate_hz)), '--seed', str(int(scn.seed)),
            '--rt-priority', str(RT_PRIORITY),     # a device keeps its own clock
            '--counts-per-turn', str(counts),
            '--plant', yaml.safe_dump(plant, default_flow_style=True).strip()]
    for key in EMULATOR_KEYS:
        flag = '--' + key.replace('_', '-')
        if isinstance(e.get(key), bool):        # a switch: the flag alone, or nothing
            args += [flag] if e[key] else []
        elif key in e:
            args += [flag, str(e[key])]
    if scn.faults:
        args += ['--faults', yaml.safe_dump(scn.faults, default_flow_style=True).strip()]
    return args


def recorder_node_params(bag, mode: str = 'lockstep', compression: str = 'none',
                         live: int = 0, split: dict | None = None) -> dict:
    """Parameters of the recorder node writing ``bag`` (every graph's, open loop too);
    ``split``: its ``max_bag_size`` (bytes) and ``max_bag_duration`` (s), if any."""
    return {'bag': str(bag), 'compression': compression, 'live_port': int(live),
            # a lockstep bag's timeline is the run's (log times from /clock)
            'log_time': 'clock' if mode == 'lockstep' else 'reception', **(split or {})}


def reference_node_params(scn: Scenario, mode: str = 'lockstep') -> dict:
    """Parameters of the reference node for this scenario."""
    return {'reference': yaml.safe_dump(scn.reference, default_flow_style=True).strip(),
            'rate_hz': float(scn.rate_hz), 'duration': float(scn.duration),
            'trigger': 'clock' if mode == 'lockstep' else 'timer',
            'use_sim_time': mode == 'lockstep'}


def controller_node_params(scn: Scenario, mode: str = 'lockstep') -> dict:
    """Parameters of the controller node: the scenario's choices and gain overrides.

    The gain sets themselves come from ``config/controllers/*.yaml``, which the node loads.
    """
    c = scn.controller
    params = {'use_sim_time': mode == 'lockstep',
              'sync': 'exact' if mode == 'lockstep' else 'latest'}
    params.update(scenario_params(CONTROLLER_PARAMETERS, dict(scn.sections, controller=c)))
    for law, axes in (c.get('gains') or {}).items():
        for axis, gains in (axes or {}).items():
            for g, v in (gains or {}).items():
                params[f'{law}.{axis}.{g}'] = float(v)
    return params


def estimator_node_params(scn: Scenario, mode: str = 'lockstep') -> dict:
    """Parameters of the estimator node: the scenario's source and gain overrides.

    The gains themselves come from ``config/estimation.yaml``, which the node loads.
    """
    e = dict(scn.estimator)
    e.setdefault('source', scn.source)
    params = {'use_sim_time': mode == 'lockstep',
              'sync': 'exact' if mode == 'lockstep' else 'latest'}
    params.update(scenario_params(ESTIMATOR_PARAMETERS, dict(scn.sections, estimator=e)))
    for group in ('ured', 'observer'):
        for axis, gains in (e.get(group) or {}).items():
            for g, v in (gains or {}).items():
                params[f'{group}.{axis}.{g}'] = float(v)
    return params


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph: how ``ros2 run`` and ``python -m`` start it, and its parameters."""

    name: str
    package: str
    executable: str
    module: str
    params: dict

    @property
    def fqn(self) -> str:
        """The node's fully qualified name."""
        return f'/trms/{self.name}'


LAYOUTS = ('container', 'isolated')
CONTAINER = 'container'             # the process name of the control graph's container
# Sample 0's wait once the gate sees every reader, when every node it waits for shares the
# plant's process: there a reader and a writer match each other in one step (the participant's
# own endpoints), so the 2 s that links between processes need would only be lost time.
IN_PROCESS_START_DELAY_S = 0.25


@dataclass(frozen=True)
class ProcessSpec:
    """One process of a graph: a single node (``ros2 run``) or a container of several."""

    name: str
    nodes: tuple

    @property
    def module(self) -> str:
        """The module a process runs: its one node's, or the container's."""
        return self.nodes[0].module if len(self.nodes) == 1 else 'trms_bringup.container'

    @property
    def args(self) -> list:
        """Arguments before ``--ros-args``: the container's node names."""
        return [] if len(self.nodes) == 1 else [n.name for n in self.nodes]

    def params(self) -> dict:
        """The params file's content: one section per node."""
        return {n.fqn: {'ros__parameters': n.params} for n in self.nodes}


def graph_processes(nodes: list, layout: str = 'container',
                    recorder_in_container: bool = True, outside_readers: bool = False) -> list:
    """How the nodes of :func:`graph_nodes` map to processes, in start order.

    ``isolated``: a process per node. ``container``: the control graph (plant or bridge,
    reference, estimator, controller) and the recorder in one container process; with
    ``recorder_in_container`` false, the recorder in a process of its own (measured slower
    in both modes: docs/performance.md). When every node is in the container and the plant's
    gate counts no reader elsewhere (``outside_readers``: the launcher's observer), sample 0
    waits ``IN_PROCESS_START_DELAY_S`` after the gate sees the graph, not 2 s.
    """
    if layout not in LAYOUTS:
        raise ConfigError(f'layout: expected one of {", ".join(LAYOUTS)}, got {layout!r}')
    if layout == 'isolated':
        return [ProcessSpec(n.name, (n,)) for n in nodes]
    inside = [n for n in nodes if n.name != 'recorder' or recorder_in_container]
    alone = [ProcessSpec(n.name, (n,)) for n in nodes if n not in inside]
    if not alone and not outside_readers:
        inside = [replace(n, params=dict(n.params, start_delay=IN_PROCESS_START_DELAY_S))
                  if n.name in ('plant', 'bridge') else n for n in inside]
    return alone + [ProcessSpec(CONTAINER, tuple(inside))]


def graph_nodes(scn: Scenario, mode: str = 'lockstep', bag: str | None = None,
                port: str | None = None, compression: str = 'none', live: int = 0,
                split: dict | None = None) -> list:
    """The nodes of a closed-loop scenario's graph, in start order, with their parameters.

    The graph launcher (``trms run``) and the ROS launch file both build the graph from this
    list, so they cannot disagree. With ``bag``, the recorder comes first (so it is stopped
    last and loses nothing), its chunks compressed with ``compression`` (none, zstd, lz4), its
    files split as ``split`` says (:func:`recorder_node_params`), and with ``live`` (a port) it
    serves what it takes to Foxglove too.
    Sample 0 waits until every subscriber of the plant's topics is connected (the
    ``start_*peers`` gates).
    """
    if not scn.closed_loop:
        raise ConfigError(f'{scn.name}: the graph needs a controller (open-loop scenarios run '
                          'the plant against trms run\'s own driver)')
    estimated = is_estimated(scn.source)
    rec = int(bag is not None)
    nodes = [NodeSpec('recorder', 'trms_analysis', 'recorder_node',
                      'trms_analysis.recorder_node',
                      recorder_node_params(bag, mode, compression, live, split))] if bag else []
    if scn.on_rig:
        if mode != 'realtime':
            raise ConfigError(f'{scn.name}: a rig runs in realtime mode only (--mode realtime)')
        if port is None:
            port = EMULATOR_LINK if scn.emulated else scn.bridge['port']
        nodes.append(NodeSpec('bridge', 'trms_bridge', 'bridge_node', 'trms_bridge.bridge_node',
                              bridge_node_params(scn, port, start_peers=int(estimated) + 1 + rec,
                                                 start_applied_peers=int(estimated) + rec)))
    else:
        # The plant's default start_delay (2 s) lets discovery settle on the links the gate
        # cannot see (with 0.25 s, one bag in a full test run lacked the first /clock and the
        # first reference; with 1 s, one run still lost its first samples under load).
        # /clock's readers in lockstep: the reference's trigger, the recorder, and the sim-time
        # clock of every node on sim time (reference, estimator, controller). Counting fewer
        # let the clocks stand in for the trigger: in a loaded CI run the gate opened before
        # the reference's trigger was matched, the first /clock went unanswered and the run
        # took the plant's lockstep timeout.
        sim_clocks = 2 + int(estimated)
        plant = plant_node_params(
            scn, mode=mode,
            start_peers=int(estimated) + int(mode != 'lockstep') + rec,
            start_applied_peers=int(estimated) + rec,
            start_state_peers=(0 if estimated else 1) + rec,
            start_clock_peers=(1 + rec + sim_clocks) if mode == 'lockstep' else 0)
        nodes.append(NodeSpec('plant', 'trms_plant', 'plant_node', 'trms_plant.plant_node',
                              plant))
    # Realtime, where the system permits (docs/plant.md): the sampling thread of the plant or
    # bridge on SCHED_FIFO; in simulation also the whole chain (plant, reference, estimator,
    # controller), so that the recorder and the launcher cannot delay it on a small machine.
    rt = RT_PRIORITY if mode == 'realtime' else 0
    chain = rt if not scn.on_rig else 0
    for spec in nodes:
        if spec.name in ('plant', 'bridge'):
            spec.params['rt_priority'] = rt
        if spec.name == 'plant':
            spec.params['rt_process_priority'] = chain
    # The reference and the estimator take their inputs only once their outputs are heard by
    # the controller (and the recorder): the plant's gate then covers the whole chain.
    readers = 1 + rec
    nodes += [NodeSpec('reference', 'trms_control', 'reference_node',
                       'trms_control.reference_node',
                       dict(reference_node_params(scn, mode), start_subscribers=readers,
                            rt_process_priority=chain))]
    if estimated:
        nodes.append(NodeSpec('estimator', 'trms_estimation', 'estimator_node',
                              'trms_estimation.estimator_node',
                              dict(estimator_node_params(scn, mode), start_subscribers=readers,
                                   rt_process_priority=chain)))
    nodes.append(NodeSpec('controller', 'trms_control', 'controller_node',
                          'trms_control.controller_node',
                          dict(controller_node_params(scn, mode), rt_process_priority=chain)))
    return nodes
