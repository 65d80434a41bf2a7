"""Several TRMS nodes in one process on one executor: the Python counterpart of rclcpp's
``component_container``.

Usage::

    trms_container plant reference controller --ros-args --params-file graph.yaml
    python -m trms_bringup.container plant reference estimator controller --ros-args ...

Each name is a node of the graph (``plant``, ``bridge``, ``reference``, ``estimator``,
``controller``, ``recorder``, ``replay``) or a ``module:Class`` of your own. The nodes stay
separate nodes, with their own names (``/trms/<name>``), parameters and topics; they only
share the process, so a message between them goes to its readers' callbacks on the
process's bus (``trms_common.node_bus``: no middleware, no second process woken up) while
no reader outside the process is matched. One params file
holds every node's section (``/trms/plant: ros__parameters: ...``), as ``ros2 launch`` passes
it; rcl gives each node its own.

The process runs until it is stopped (SIGINT, SIGTERM, its launcher dying) or every node that
can finish (plant, bridge, reference, replay: their ``duration``) has finished. A node that
fails, at start-up or in a callback, is named on stderr and the container stops with a
non-zero exit code. Realtime sampling (the plant) runs on the executor's thread between
callbacks (``trms_common.ros_spinner.Spinner``).
"""
from __future__ import annotations

import importlib
import sys

from trms_common.ros_entry import EXIT_CONFIG, run_nodes

PROG = 'trms_container'
NODES = {
    'plant': 'trms_plant.plant_node:PlantNode',
    'bridge': 'trms_bridge.bridge_node:BridgeNode',
    'reference': 'trms_control.reference_node:ReferenceNode',
    'estimator': 'trms_estimation.estimator_node:EstimatorNode',
    'controller': 'trms_control.controller_node:ControllerNode',
    'recorder': 'trms_analysis.recorder_node:RecorderNode',
    'replay': 'trms_analysis.replay_node:ReplayNode',
    'live': 'trms_analysis.live_node:LiveNode',
}


def node_class(name: str):
    """The node class for a graph name or a ``module:Class``; ValueError if there is none."""
    target = NODES.get(name, name)
    module, _, cls = target.partition(':')
    if not cls:
        raise ValueError(f'unknown node {name!r} (one of {", ".join(NODES)}, or module:Class)')
    try:
        return getattr(importlib.import_module(module), cls)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f'{name}: cannot load {target}: {exc}') from None


def node_parameters(name: str) -> tuple:
    """The parameter declarations of a graph node (its module's ``parameter_table()``)."""
    module = NODES[name].partition(':')[0]
    return importlib.import_module(module).parameter_table()


def main(argv=None) -> int:
    """``trms_container NODE... --ros-args ...``: the named nodes in this process, on one
    executor; the exit code."""
    argv = list(sys.argv if argv is None else argv)
    cut = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    names = argv[1:cut]
    if not names or any(n in ('-h', '--help') for n in names):
        print(__doc__.split('\n\n', 2)[1], file=sys.stderr)
        return 0 if names else EXIT_CONFIG
    try:
        classes = [node_class(n) for n in names]
    except ValueError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return EXIT_CONFIG
    if len(set(names)) != len(names):
        print(f'{PROG}: error: a node is named twice: {" ".join(names)}', file=sys.stderr)
        return EXIT_CONFIG
    return run_nodes(PROG, dict(zip(names, classes)), args=[argv[0]] + argv[cut:])


if __name__ == '__main__':
    raise SystemExit(main())
