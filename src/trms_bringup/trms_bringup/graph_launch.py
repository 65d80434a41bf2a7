"""Start a graph of node processes and watch it from this process.

:class:`Graph` writes each process's ``--params-file``, starts each node as its own process
(exactly as ``ros2 run <pkg> <exe> --ros-args --params-file ...`` would) or several nodes in
one container process (``trms_container``), hosts an observer (or driver) node in this
process, spins until a condition holds, and stops everything: no process is left behind,
every exit code is collected, and a node that dies is reported by name.
"""
from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import rclpy
from rclpy.context import Context

from trms_common.ros_executor import make_executor, teardown_nodes

from .processes import (DDS_PROFILE_VAR, DISCOVERY_DEFAULT, DISCOVERY_VAR, DomainLease,
                        NodeProcess, dds_profile, ros_env, use_dds_profile, write_params,
                        write_params_file)


SOURCES = ('plant', 'bridge')      # the node that owns the samples: simulator or rig
PARTS = ('all', 'rig', 'control')   # a whole graph, or one host's side of a split one


class GraphError(RuntimeError):
    """A node failed to start or died; the message names it and says why."""


class Graph:
    """Node processes plus in-process nodes on one private ROS domain.

    Use as a context manager; :meth:`stop` (also on exit) stops every process.
    """

    def __init__(self, run_dir: Path, domain_id: int | None = None, peer: str | None = None):
        self.run_dir = Path(run_dir)
        # Without an explicit domain, lease a free one (released when the graph stops).
        self.lease = DomainLease() if domain_id is None else None
        self.domain_id = self.lease.domain_id if self.lease else domain_id
        self.env = ros_env(self.domain_id, log_dir=self.run_dir / 'logs' / 'ros')
        if peer:
            # The other host of a split graph: discovered by unicast (as well as by the
            # subnet's multicast), and every message over UDP (config/fastdds_udp.xml).
            for env in (self.env, os.environ):
                env['ROS_STATIC_PEERS'] = peer
                env[DDS_PROFILE_VAR] = str(dds_profile().with_name('fastdds_udp.xml'))
        self.procs: list[NodeProcess] = []
        self.nodes = []
        self.exit_codes: dict = {}
        self.ctx = Context()
        # This process's participant too (Fast DDS reads the profile at the process's first).
        use_dds_profile(os.environ)
        os.environ.setdefault(DISCOVERY_VAR, DISCOVERY_DEFAULT)
        rclpy.init(context=self.ctx, domain_id=self.domain_id, args=[sys.argv[0]])
        self.executor = make_executor(context=self.ctx)
        self._stopped = False

    def add(self, name: str, module: str, node_fqn: str, params: dict) -> NodeProcess:
        """Start ``python -m module`` with ``params`` as its params file."""
        pfile = write_params(self.run_dir / 'params' / f'{name}.yaml', node_fqn, params)
        proc = NodeProcess(name, module, pfile, self.run_dir / 'logs' / f'{name}.log',
                           self.env).start()
        self.procs.append(proc)
        return proc

    def add_processes(self, spec) -> NodeProcess:
        """Start a :class:`~trms_bringup.graph_spec.ProcessSpec`: one node, or a container."""
        pfile = write_params_file(self.run_dir / 'params' / f'{spec.name}.yaml', spec.params())
        proc = NodeProcess(spec.name, spec.module, pfile,
                           self.run_dir / 'logs' / f'{spec.name}.log', self.env,
                           extra_args=spec.args).start()
        self.procs.append(proc)
        return proc

    def add_process(self, name: str, module: str, args: list) -> NodeProcess:
        """Start ``python -m module args`` (a process that is not a ROS node)."""
        proc = NodeProcess(name, module, None, self.run_dir / 'logs' / f'{name}.log', self.env,
                           extra_args=list(args)).start()
        self.procs.append(proc)
        return proc

    def wait_for_path(self, path: Path, name: str, timeout: float = 10.0) -> None:
        """Wait until process ``name`` has created ``path``."""
        proc = next(p for p in self.procs if p.name == name)
        end = time.monotonic() + timeout
        while not Path(path).exists():
            if proc.poll() is not None:
                raise GraphError(f'{name} exited with code {proc.poll()}: {proc.last_error()}')
            if time.monotonic() > end:
                raise GraphError(f'{name} did not create {path} within {timeout:g} s')
            time.sleep(0.02)

    def node(self, factory: Callable, *args, **kw):
        """Create a node in this process (``factory(*args, context=..., **kw)``)."""
        n = factory(*args, context=self.ctx, **kw)
        self.nodes.append(n)
        self.executor.add_node(n)
        return n

    def check(self, allow_exit: tuple = ()) -> None:
        """GraphError if a process has exited (with 0, those in ``allow_exit`` may)."""
        for p in self.procs:
            code = p.poll()
            if code is not None and not (p.name in allow_exit and code == 0):
                raise GraphError(f'node {p.name} exited with code {code}: {p.last_error()}')

    def spin_until(self, done: Callable[[], bool], timeout: float, *,
                   progress: Callable | None = None, allow_exit: tuple = ()) -> float:
        """Spin until ``done()``; raise GraphError on a dead node or the timeout."""
        start = time.monotonic()
        last = checked = start
        while not done():
            self.executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if now - checked >= 0.02:   # not per message: a 1 kHz reader here must keep up
                self.check(allow_exit)
                checked = now
            if now - start > timeout:
                self.check(allow_exit)
                raise GraphError(f'timed out after {timeout:.0f} s')
            if progress is not None and now - last >= 1.0:
                progress()
                last = now
        return time.monotonic() - start

    def spin_for(self, seconds: float) -> None:
        """Spin this process's nodes for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def wait_exit(self, name: str, timeout: float) -> int | None:
        """Spin while waiting for process ``name`` to exit by itself."""
        proc = next(p for p in self.procs if p.name == name)
        end = time.monotonic() + timeout
        while proc.poll() is None and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
        return proc.poll()

    def stop(self) -> dict:
        """Stop every process, take this process's nodes down and release the domain lease; the
        exit codes (a second call returns them again)."""
        if self._stopped:
            return self.exit_codes
        self._stopped = True
        from .processes import stop_all
        try:
            self.exit_codes = stop_all(self.procs)
        finally:
            teardown_nodes(self.executor, self.nodes, self.ctx)
            if self.lease is not None:
                self.lease.release()
        return self.exit_codes

    def __enter__(self) -> 'Graph':
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


@dataclass
class LockstepResult:
    """An open-loop run's result: the driver node, the processes' exit codes, the wall time, the
    run folder and the bag."""
    driver: object
    exit_codes: dict
    wall_s: float
    run_dir: Path
    bag: Path | None = None


def run_plant_with_driver(plant_params: dict, policy: Callable, samples: int, run_dir: Path, *,
                          domain_id: int | None = None, timeout: float = 120.0,
                          progress: Callable | None = None, record: bool = False,
                          compression: str = 'none', split: dict | None = None
                          ) -> LockstepResult:
    """Run the plant node (own process) against a driver in this process.

    ``plant_params`` are the plant node's ``ros__parameters`` (``mode`` defaults to lockstep);
    its ``duration`` is set to ``samples`` periods. With ``record``, a recorder (its own
    process, started first and stopped last) writes the run to ``run_dir/bag``, and the
    plant's start gates wait for it as for the driver; :attr:`LockstepResult.bag` names it.
    """
    from .graph_spec import recorder_node_params

    params = dict(plant_params)
    params.setdefault('mode', 'lockstep')
    params['duration'] = samples / float(params.get('rate_hz', 1000.0))
    bag = Path(run_dir) / 'bag' if record else None
    if record:
        # the recorder reads every topic of the plant's: one more reader behind each gate
        for gate in ('start_peers', 'start_applied_peers', 'start_state_peers'):
            params[gate] = int(params.get(gate, 1 if gate == 'start_peers' else 0)) + 1
        if params['mode'] == 'lockstep':
            params['start_clock_peers'] = int(params.get('start_clock_peers', 0)) + 1
    with Graph(run_dir, domain_id) as g:
        if record:
            g.add('recorder', 'trms_analysis.recorder_node', '/trms/recorder',
                  recorder_node_params(bag, params['mode'], compression, split=split))
        g.add('plant', 'trms_plant.plant_node', '/trms/plant', params)
        return _drive(g, 'plant', policy, samples, timeout, progress, bag)


def run_rig_with_driver(scn, policy: Callable, run_dir: Path, *,
                        domain_id: int | None = None, progress: Callable | None = None,
                        compression: str = 'none', split: dict | None = None,
                        timeout: float | None = None) -> LockstepResult:
    """An open-loop experiment on the rig path: the bridge (and, for an emulated rig, the
    device emulator) in realtime, answered sample by sample by a driver in this process
    (``policy(k, t, y)``), recorded to ``run_dir/bag`` by a recorder of its own."""
    from .graph_spec import bridge_node_params, emulator_args, recorder_node_params
    from .scenario import RT_PRIORITY

    link = Path(run_dir).resolve() / 'rig.pty' if scn.emulated else None
    bag = Path(run_dir) / 'bag'
    # the driver and the recorder read the measurement and the applied voltages
    params = bridge_node_params(scn, str(link) if link else scn.bridge['port'], start_peers=2,
                                start_applied_peers=2, rt_priority=RT_PRIORITY)
    with Graph(run_dir, domain_id) as g:
        if link is not None:
            g.add_process('emulator', 'trms_bridge.emulator', emulator_args(scn, str(link)))
            g.wait_for_path(link, 'emulator')
        g.add('recorder', 'trms_analysis.recorder_node', '/trms/recorder',
              recorder_node_params(bag, 'realtime', compression, split=split))
        g.add('bridge', 'trms_bridge.bridge_node', '/trms/bridge', params)
        return _drive(g, 'bridge', policy, scn.steps,
                      timeout if timeout is not None else 60.0 + 10.0 * scn.duration,
                      progress, bag)


def _drive(g: Graph, source: str, policy: Callable, samples: int, timeout: float,
           progress: Callable | None, bag: Path | None) -> LockstepResult:
    """Answer ``source``'s samples with ``policy`` from a driver node here until ``samples``
    were seen, let the source finish (its last applied command and diagnostics come after the
    last sample) and stop the graph."""
    from .driver_node import LockstepDriver
    driver = g.node(LockstepDriver, policy, samples)
    report = (lambda: progress(len(driver.measurements), samples)) if progress else None
    wall = g.spin_until(lambda: driver.done, timeout, progress=report, allow_exit=(source,))
    g.wait_exit(source, 5.0)
    g.spin_for(0.2 if bag is not None else 0.1)
    codes = g.stop()
    return LockstepResult(driver=driver, exit_codes=codes, wall_s=wall, run_dir=g.run_dir,
                          bag=bag)


def bag_run_data(bag: Path, info: dict):
    """The run's data as its bag holds it (RunData, with ``info`` and the bag's timing)."""
    from trms_analysis.bag import BagError, read_bag, run_data, timing
    try:
        recorded = read_bag(bag)
        data = run_data(recorded)
    except BagError as exc:
        raise GraphError(f'the run\'s bag: {exc}') from None
    data.info = dict(info, timing=timing(recorded))
    return data


def run_scenario_graph(scn, run_dir: Path, *, mode: str = 'lockstep',
                       layout: str = 'container', recorder_in_container: bool = True,
                       domain_id: int | None = None, progress: Callable | None = None,
                       timeout: float | None = None, record: bool = True,
                       compression: str = 'none', live: int = 0, part: str = 'all',
                       peer: str | None = None, split: dict | None = None):
    """Run a closed-loop scenario through the graph: plant (or bridge), reference, estimator
    (when the controller's source is an estimator) and controller, in one container process
    with the recorder (``layout='container'``; ``recorder_in_container=False`` keeps the
    recorder apart) or each its own process (``'isolated'``), watched by an observer here.
    ``compression``: the bag's chunk compression (none, zstd, lz4); ``split``: its files'
    ``max_bag_size`` (bytes) and ``max_bag_duration`` (s); ``live``: a port on which the
    recorder serves the run to Foxglove (0: none).

    Split across two hosts (``part``, ``peer``: the other host's address): ``'rig'`` starts the
    plant or bridge (and the device emulator) only, and returns (None, exit codes, wall
    seconds) when it has finished; ``'control'`` starts the rest (reference, estimator,
    controller, recorder), waits for the rig's samples, and returns the run from the bag as
    usual. Both sides need the same ``domain_id``; with ``peer`` every message goes over UDP.
    Returns (RunData, exit codes, wall seconds)."""
    from .driver_node import Observer
    from .graph_spec import emulator_args, graph_nodes, graph_processes

    _check_split(part, domain_id, record, live)
    n = scn.steps
    # Both sides build the whole graph's nodes (so the plant's start gates count the recorder
    # and the controller on the other host), then start their own.
    bag = Path(run_dir) / 'bag' if record else None
    link = Path(run_dir).resolve() / 'rig.pty' if scn.emulated else None
    nodes = graph_nodes(scn, mode, bag=bag, port=str(link) if link else None,
                        compression=compression, live=live, split=split)
    source = next(s for s in nodes if s.name in SOURCES)
    if part == 'rig':
        nodes, record = [source], False
    elif part == 'control':
        nodes = [s for s in nodes if s is not source]
    if not record and part == 'all':
        # The observer here subscribes to the measurement too; the gates count the graph's own
        # subscribers, so sample 0 still waits for them. With a recorder, the observer only
        # listens to /diagnostics: every subscriber of a 1 kHz topic costs its publisher a
        # delivery per sample, which the realtime loop feels.
        source.params['start_peers'] += 1
    processes = graph_processes(nodes, layout, recorder_in_container,
                                outside_readers=not record or part != 'all')
    # The processes that end by themselves: the one with the plant (or bridge), and the
    # reference's (done at the scenario's end).
    ending = tuple(p.name for p in processes
                   if any(x.name in SOURCES + ('reference',) for x in p.nodes))
    source_proc_name = next((p.name for p in processes
                             if any(x.name == source.name for x in p.nodes)), None)
    timeout = timeout if timeout is not None else 60.0 + 10.0 * scn.duration
    with Graph(run_dir, domain_id, peer=peer) as g:
        if link is not None and part != 'control':
            # The emulated rig first (stopped last): the bridge finds its port at start-up.
            g.add_process('emulator', 'trms_bridge.emulator', emulator_args(scn, str(link)))
            g.wait_for_path(link, 'emulator')
        for spec in processes:
            g.add_processes(spec)
        obs = g.node(Observer, n, topics=() if record or part != 'all' else None)
        report = (lambda: progress(obs.samples_seen, n)) if progress else None
        source_proc = next((p for p in g.procs if p.name == source_proc_name), None)

        def finished() -> bool:
            # With a recorder, the run is over when the plant (or bridge) has finished: the
            # recorder is stopped last and drains what is still on its way. On the control
            # side of a split graph the plant is elsewhere: its last diagnostics say it.
            if source_proc is None:
                return obs.samples_seen >= n
            return obs.done or ((record or part == 'rig') and source_proc.poll() == 0)

        wall = g.spin_until(finished, timeout, progress=report, allow_exit=ending)
        if source_proc is not None:
            g.wait_exit(source_proc_name, 5.0)
        g.spin_for(0.2 if part == 'all' else 1.0)
        codes = g.stop()
    if part == 'rig':
        return None, codes, wall
    info = {'mode': mode, 'layout': layout, 'backend': source.name, 'domain_id': g.domain_id,
            'bag': str(bag) if bag else None}
    return _run_result(obs, bag, info), codes, wall


def _check_split(part: str, domain_id, record: bool, live: int) -> None:
    """GraphError for a combination of a split graph's options that cannot run."""
    if part not in PARTS:
        raise GraphError(f'part: expected one of {", ".join(PARTS)}, got {part!r}')
    if part != 'all' and domain_id is None:
        raise GraphError('a graph split across hosts needs the same --domain-id on both')
    if part != 'all' and not record:
        raise GraphError('a graph split across hosts records on its control side')
    if live and not record:
        raise GraphError('the live view is served by the recorder: it needs the bag')


def _run_result(obs, bag, info: dict):
    """The run's data: from the bag when there is one (the recorder is gated into the start
    of the run, the observer here is not), else what the observer saw; with the last
    diagnostics of the plant and the controller in its info."""
    info = dict(info, plant_diagnostics=_values(obs.last_diagnostics('trms/plant')),
                controller_diagnostics=_values(obs.last_diagnostics('trms/controller')))
    if bag is None:
        return obs.run_data(info)
    return bag_run_data(bag, dict(info, samples_reported_live=obs.samples_seen))


def _values(status) -> dict:
    if status is None:
        return {}
    out = {kv.key: kv.value for kv in status.values}
    out['message'] = status.message
    return out
