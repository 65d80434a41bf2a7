"""``trms params``: a node's parameters as a documented YAML."""
from __future__ import annotations

import sys

from .common import EXIT_USAGE, add_verb


def cmd_params(args) -> int:
    """``trms params NODE``: the node's parameters as a documented YAML on stdout.

    Print a node's parameters with their defaults, units, accepted values and whether they may
    change live: a --params-file that changes nothing, to copy and edit.
    """
    from trms_common.parameters import document

    from ..container import NODES, node_parameters
    if args.node not in NODES:
        print(f'trms params: error: unknown node {args.node!r}; one of {", ".join(NODES)}',
              file=sys.stderr)
        return EXIT_USAGE
    table = node_parameters(args.node)
    if args.node == 'plant':
        from trms_plant.node_parameters import PLANT_YAML_HEADER as header
    else:
        header = (f'Parameters of /trms/{args.node}, each with its default (written by `trms '
                  f'params {args.node}`).', 'Every key is optional; ros2 param describe gives '
                  'the same descriptions and ranges.')
    sys.stdout.write(document(table, f'/trms/{args.node}', header))
    return 0


def add_params(sub) -> None:
    """``trms params``: a node's parameters."""
    pa = add_verb(sub, cmd_params, "a node's parameters as a documented YAML")
    pa.add_argument('node', help='plant, bridge, reference, estimator, controller, recorder or '
                                 'replay')
