"""``trms replay``: a bag published back into the graph, optionally re-running a node on it.

Without a node to re-run, the replay node alone publishes the bag on the chosen ROS domain, for
nodes the user started (as ``ros2 bag play`` would). With ``rerun`` (``estimator`` or
``controller``), the graph is that node, a recorder and the replay node, on a private domain:
the node's inputs are replayed (never its recorded outputs), its new outputs are recorded into a
new bag next to the replayed inputs, and they are compared with the outputs the original bag
holds, sample by sample (matched by stamp).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from trms_common.sources import state_topic

from .graph_launch import Graph, GraphError
from .graph_spec import controller_node_params, estimator_node_params, NodeSpec

CLOCK = '/clock'


@dataclass
class ReplayResult:
    """A replay's result: the new bag (re-runs), the topics replayed, the wall time, the exit
    codes and, for a re-run, its output topic and the outputs expected, produced and compared
    with the original's."""
    bag: Path | None                    # the new bag (re-runs only)
    replayed_topics: list
    wall_s: float
    exit_codes: dict
    output_topic: str | None = None
    expected: int = 0                   # outputs the re-run node should have produced
    produced: int = 0
    compared: int = 0                   # outputs matched by stamp with the original ones
    max_abs_diff: float | None = None   # over every compared value (None: nothing to compare)
    notes: list = field(default_factory=list)


class _Quiet:
    """True once ``value()`` has not changed for ``seconds``."""

    def __init__(self, value: Callable, seconds: float):
        self.value, self.seconds = value, seconds
        self.last, self.since = None, time.monotonic()

    def __call__(self) -> bool:
        v = self.value()
        if v != self.last:
            self.last, self.since = v, time.monotonic()
        return time.monotonic() - self.since >= self.seconds


def rerun_plan(rerun: str, scn, recorded: dict, source: str | None = None) -> tuple:
    """(node spec, topics to replay, start gate, output topic, input topic whose messages each
    give one output) of a re-run of ``rerun`` with scenario ``scn``'s parameters."""
    inputs = ['/trms/measurement', '/trms/reference', '/trms/applied_command',
              '/trms/state/truth']
    if rerun == 'estimator':
        params = estimator_node_params(scn, 'lockstep')
        params['source'] = source or ('observer' if params['source'] == 'truth'
                                      else params['source'])
        params.update(use_sim_time=True, sync='exact', start_subscribers=1)     # the recorder
        spec = NodeSpec('estimator', 'trms_estimation', 'estimator_node',
                        'trms_estimation.estimator_node', params)
        consumed, output, per = (['/trms/measurement', '/trms/applied_command'],
                                 '/trms/state/estimate', '/trms/measurement')
    elif rerun == 'controller':
        params = controller_node_params(scn, 'lockstep')
        params.update(use_sim_time=True, sync='exact')
        state = '/trms/' + state_topic(params.get('source', 'truth'))
        spec = NodeSpec('controller', 'trms_control', 'controller_node',
                        'trms_control.controller_node', params)
        consumed, output, per = [state, '/trms/reference'], '/trms/command', state
        inputs.append(state)
    else:
        raise GraphError(f'--rerun: expected estimator or controller, got {rerun!r}')
    missing = [t for t in consumed if not recorded.get(t)]
    if missing:
        raise GraphError(f'the bag has no {", ".join(missing)}, which the {rerun} needs')
    topics = [t for t in dict.fromkeys(inputs) if recorded.get(t) and t != output]
    gate = {t: 2 if t in consumed else 1 for t in topics}      # the node and the recorder
    return spec, topics, gate, output, per


def replay_graph(bag_path, run_dir: Path, *, rerun: str | None = None, scn=None,
                 rate: float = 1.0, topics=None, domain_id: int | None = None,
                 source: str | None = None, progress: Callable | None = None) -> ReplayResult:
    """Replay ``bag_path``; with ``rerun`` (estimator or controller), that node re-run on the
    recorded inputs on a private domain, its outputs recorded and compared."""
    from trms_analysis.bag import BagError, read_bag
    try:
        original = read_bag(bag_path)
    except BagError as exc:
        raise GraphError(str(exc)) from None
    recorded = {t: original.count(t) for t in original.messages}
    params = {'bag': str(Path(bag_path).resolve()), 'rate': float(rate)}
    if rerun is None:
        if topics:
            params['topics'] = ','.join(topics)
        duration = original.duration_s
        with Graph(run_dir, domain_id) as g:
            proc = g.add('replay', 'trms_analysis.replay_node', '/trms/replay', params)
            t0, total = time.monotonic(), int(duration / rate) + 2
            report = (lambda: progress(min(int(time.monotonic() - t0), total), total)) \
                if progress else None
            wall = g.spin_until(lambda: proc.poll() == 0, 60.0 + 2.0 * duration / rate,
                                progress=report, allow_exit=('replay',))
            codes = g.stop()
        return ReplayResult(None, list(topics or [t for t, n in recorded.items() if n]), wall,
                            codes)
    spec, rtopics, gate, output, per = rerun_plan(rerun, scn, recorded, source)
    if topics:
        rtopics = [t for t in topics if t in rtopics]
    wait_for = [f'{t}:{n}' for t, n in gate.items() if t in rtopics]
    params.update(topics=','.join(rtopics), wait_for=','.join(wait_for))
    expected = recorded[per]
    new_bag = Path(run_dir) / 'bag'
    from trms_common.ros_messages import TOPICS
    from .driver_node import Counter
    with Graph(run_dir, domain_id) as g:
        g.add('recorder', 'trms_analysis.recorder_node', '/trms/recorder',
              {'bag': str(new_bag)})
        g.add(spec.name, spec.module, spec.fqn, spec.params)
        counter = g.node(Counter, output, TOPICS[output])
        # The replay starts once its readers are there; the counter here is not one of them,
        # so it is matched to the re-run node first (volatile outputs: a counter matched late
        # misses the first ones, as it did on a loaded machine).
        g.spin_until(lambda: counter.sub.get_publisher_count() >= 1, 60.0)
        replay = g.add('replay', 'trms_analysis.replay_node', '/trms/replay', params)
        quiet = _Quiet(lambda: counter.count, 2.0)

        def finished() -> bool:
            return counter.count >= expected or (replay.poll() == 0 and quiet())

        report = (lambda: progress(counter.count, expected)) if progress else None
        wall = g.spin_until(finished, 60.0 + 10.0 * expected * 1e-3 / rate, progress=report,
                            allow_exit=('replay',))
        g.wait_exit('replay', 10.0)
        g.spin_for(0.3)
        codes = g.stop()
    res = ReplayResult(new_bag, rtopics, wall, codes, output, expected, counter.count)
    compare_outputs(res, original, read_bag(new_bag))
    return res


def compare_outputs(res: ReplayResult, original, new) -> None:
    """Fill ``res`` with the comparison of the re-run's outputs with the recorded ones."""
    from trms_common.layout import efforts, state_from_msg
    read = efforts if res.output_topic == '/trms/command' else state_from_msg
    res.produced = new.count(res.output_topic)
    if not original.count(res.output_topic):
        res.notes.append(f'the original bag has no {res.output_topic} to compare with')
        return
    s0, v0 = original.table(res.output_topic, read)
    s1, v1 = new.table(res.output_topic, read)
    common, i0, i1 = np.intersect1d(s0, s1, return_indices=True)
    res.compared = int(common.size)
    if common.size:
        a, b = v0[i0], v1[i1]
        both = np.isfinite(a) & np.isfinite(b)
        if (np.isfinite(a) != np.isfinite(b)).any():
            res.notes.append('some values are NaN in one bag only')
        res.max_abs_diff = float(np.abs(a[both] - b[both]).max()) if both.any() else 0.0
