"""The ``trms`` command line.

- ``trms run [SCENARIO]``: the scenario through the ROS graph (the control nodes in one
  container process, or a process per node with ``--layout isolated``), recorded to
  ``<out>/bag`` (rosbag2/MCAP) and analysed from that bag.
- ``trms sim [SCENARIO]``: the same scenario through the in-process engine.
- ``trms analyze BAG``: metrics, timing, JSON and figures of a recorded bag.
- ``trms compare BAG...``: recorded runs side by side (table, JSON, overlay figures).
- ``trms replay BAG``: a bag published back with /clock; ``--rerun estimator|controller``
  re-runs that node on the recorded inputs into a new bag and compares its outputs.
- ``trms reproduce``: the paper's simulation cases in process, into one report
  (``trms_studies.reproduce``).
- ``trms montecarlo SCENARIO``: the scenario on perturbed plants, many runs on the batch
  engine: per law the metrics' distribution and the share within the bounds
  (``trms_studies.montecarlo``).
- ``trms tune SCENARIO --law L``: the law's gains searched over a Monte Carlo set, written
  as a gain file (``trms_studies.tune``); ``--gains FILE`` applies one to run, sim and
  montecarlo.
- ``trms params NODE``: a node's parameters as a documented YAML.

run and sim write the same files under ``--out`` (``trajectory.csv``, ``metrics.json``,
``summary.json``) and print the same metrics table. Errors are one line on stderr with a
non-zero exit status: 2 for a bad scenario or option, 1 for a run that failed.

Tab completion (verbs, options, scenario names, laws, bag folders) through argcomplete:
``eval "$(.venv/bin/register-python-argcomplete trms)"`` (README).
"""
from __future__ import annotations

import argparse
import sys

from trms_common.config import ConfigError

from .verbs.bags import add_analyze, add_bag, add_compare, add_replay
from .verbs.common import EXIT_USAGE
from .verbs.params import add_params
from .verbs.run import add_run, add_sim
from .verbs.studies import add_identify, add_montecarlo, add_reproduce, add_tune

# One function per verb, in the order ``trms --help`` lists them.
VERBS = (add_run, add_sim, add_analyze, add_compare, add_replay, add_bag, add_reproduce,
         add_montecarlo, add_tune, add_identify, add_params)


def build_parser() -> argparse.ArgumentParser:
    """The ``trms`` parser: one subparser per verb (:data:`VERBS`)."""
    ap = argparse.ArgumentParser(prog='trms', description='TRMS ROS 2 control stack.')
    sub = ap.add_subparsers(dest='verb', metavar='VERB')
    for add in VERBS:
        add(sub)
    return ap


def main(argv=None) -> int:
    """``trms VERB ...``: the verb's exit code (2 for a bad option or scenario, one line on
    stderr)."""
    ap = build_parser()
    if argv is None:
        import argcomplete
        argcomplete.autocomplete(ap)    # answers a shell's completion request, and exits
    args = ap.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    if not getattr(args, 'func', None):
        ap.print_help()
        return EXIT_USAGE
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f'trms {args.verb}: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f'\ntrms {args.verb}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    raise SystemExit(main())
