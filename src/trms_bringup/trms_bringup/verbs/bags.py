"""``trms analyze``, ``trms compare``, ``trms replay`` and ``trms bag info``: the verbs on
recorded bags."""
from __future__ import annotations

import sys
from pathlib import Path

from ..scenario import DEFAULT_SCENARIO, load_scenario
from .common import (EXIT_ERROR, EXIT_USAGE, LONG_BAG_BYTES, Progress, add_verb, complete_bag,
                     run_folder)


def cmd_analyze(args) -> int:
    """``trms analyze BAG``: the bag's metrics and timing, printed, and as JSON and figures if
    asked.

    Per-axis metrics and loop timing of a recorded bag (rosbag2/MCAP directory or .mcap file);
    recovers what a truncated bag holds.
    """
    from trms_analysis.analyze import analyze, plot, print_report, write_json
    from trms_analysis.bag import BagError
    bar = Progress(0, args.quiet, unit='MiB read', scale=2 ** 20)

    def progress(done, total):
        if total >= LONG_BAG_BYTES:         # a bar only where reading takes a while
            bar(done, total)

    try:
        metrics, data, bag = analyze(args.bag, window=args.window, progress=progress)
    except BagError as exc:
        bar.close()
        print(f'trms analyze: error: {exc}', file=sys.stderr)
        return EXIT_ERROR
    bar.close()
    info = metrics['bag']
    if bag.truncated:
        print(f'trms analyze: recovered a truncated bag ({bag.reason}): {info["samples"]} '
              f'samples, up to t = {info["recovered_until_s"]:.3f} s', file=sys.stderr)
    print_report(metrics, f'{args.bag} ({info["samples"]} samples'
                          f'{", recovered" if bag.truncated else ""})')
    if args.json:
        write_json(metrics, args.json)
        print(f'json: {args.json}')
    if args.plots:
        files = plot(data, bag, args.plots)
        print('plots: ' + ', '.join(str(f) for f in files))
    return 0


def cmd_compare(args) -> int:
    """``trms compare BAG...``: recorded runs side by side.

    Metrics of several bags side by side (a Markdown table in the shape of the paper's Table 4)
    and overlay figures.
    """
    from trms_analysis.analyze import compare, compare_plots, compare_table, write_json
    from trms_analysis.bag import BagError
    try:
        rows = compare(args.bags, window=args.window)
    except BagError as exc:
        print(f'trms compare: error: {exc}', file=sys.stderr)
        return EXIT_ERROR
    print(compare_table(rows))
    if args.json:
        write_json({label: m for label, m, _, _ in rows}, args.json)
        print(f'json: {args.json}')
    if args.plots:
        print('plots: ' + ', '.join(str(f) for f in compare_plots(rows, args.plots)))
    return 0


def cmd_replay(args) -> int:
    """``trms replay BAG``: the bag published back; with ``--rerun``, a node re-run on it and
    compared.

    Publish a recorded bag back at the recorded pace (times --rate) with /clock. With --rerun,
    re-run the estimator or the controller on the recorded inputs (private ROS domain), record
    its outputs into a new bag and compare them with the original ones.
    """
    import os

    from ..graph_launch import GraphError
    from ..replay_launch import replay_graph
    if args.rate <= 0:
        print('trms replay: error: --rate must be > 0', file=sys.stderr)
        return EXIT_USAGE
    if not Path(args.bag).exists():
        print(f'trms replay: error: {args.bag}: no such bag', file=sys.stderr)
        return EXIT_ERROR
    scn = load_scenario(args.scenario, law=args.law) if args.rerun else None
    run_dir = run_folder(args.out, Path(args.bag).name, 'replay')
    run_dir.mkdir(parents=True, exist_ok=True)
    domain = args.domain_id
    if domain is None and not args.rerun:          # publish where the user's nodes listen
        domain = int(os.environ.get('ROS_DOMAIN_ID', '0') or 0)
    what = f're-running the {args.rerun} on it' if args.rerun else f'on ROS domain {domain}'
    print(f'trms replay: {args.bag} at rate {args.rate:g}, {what}; output in {run_dir}',
          file=sys.stderr)
    bar = Progress(0, args.quiet, unit='outputs' if args.rerun else 's')
    try:
        res = replay_graph(args.bag, run_dir, rerun=args.rerun, scn=scn, rate=args.rate,
                           topics=args.topics, domain_id=domain, source=args.source,
                           progress=bar)
    except GraphError as exc:
        bar.close()
        print(f'trms replay: error: {exc} (logs in {run_dir / "logs"})', file=sys.stderr)
        return EXIT_ERROR
    if args.rerun:
        bar(res.produced, res.expected)
    bar.close()
    from dataclasses import asdict

    from trms_analysis.analyze import write_json
    summary = asdict(res)
    write_json(summary, run_dir / 'replay.json')
    print(f'replayed {", ".join(res.replayed_topics)} in {res.wall_s:.1f} s')
    if args.rerun:
        print(f'{args.rerun}: {res.produced} of {res.expected} outputs on {res.output_topic}, '
              f'recorded with the replayed inputs in {res.bag}')
        if res.max_abs_diff is not None:
            print(f'against the original bag: {res.compared} samples compared, max |difference| '
                  f'{res.max_abs_diff:.3g}' + (' (identical)' if res.max_abs_diff == 0 else ''))
        for note in res.notes:
            print(f'note: {note}')
    print(f'summary: {run_dir / "replay.json"}')
    bad = {k: c for k, c in res.exit_codes.items() if c != 0}
    if bad or (args.rerun and res.produced < res.expected):
        print(f'trms replay: error: node exit codes {bad}, {res.produced}/{res.expected} '
              f'outputs (logs in {run_dir / "logs"})', file=sys.stderr)
        return EXIT_ERROR
    return 0


def cmd_bag_info(args) -> int:
    """``trms bag info BAG``: what ``ros2 bag info`` prints, or the same as JSON.

    What ros2 bag info prints: files, size, storage, duration, start and end, messages per
    topic with type and serialization, compression.
    """
    import json

    from trms_analysis.bag import BagError, read_bag
    from trms_analysis.baginfo import bag_info, format_info
    try:
        info = bag_info(read_bag(args.bag))
    except BagError as exc:
        print(f'trms bag info: error: {exc}', file=sys.stderr)
        return EXIT_ERROR
    print(json.dumps(info, indent=1) if args.json else format_info(info))
    return 0


def add_bag(sub) -> None:
    """``trms bag info``: a bag's files, duration and topics, as ``ros2 bag info`` says them."""
    bag = sub.add_parser('bag', help='what a bag holds (trms bag info BAG)',
                         description='Bag tools for users without the ROS command line.')
    tools = bag.add_subparsers(dest='tool', metavar='TOOL', required=True)
    info = add_verb(tools, cmd_bag_info, 'files, size, duration, topics (as ros2 bag info)',
                    name='info')
    info.add_argument('bag', help='bag directory (or .mcap file)').completer = complete_bag
    info.add_argument('--json', action='store_true', help='print the facts as JSON')


def add_analyze(sub) -> None:
    """``trms analyze``: a recorded bag's metrics and figures."""
    an = add_verb(sub, cmd_analyze, 'metrics and figures of a recorded bag')
    an.add_argument('bag', help='bag directory (or .mcap file)').completer = complete_bag
    an.add_argument('--window', default=None, help='T0:T1 in seconds from the first sample')
    an.add_argument('--json', default=None, help='write the metrics to this JSON file')
    an.add_argument('--plots', default=None, help='write PNG figures into this folder')
    an.add_argument('--quiet', action='store_true', help='no progress bar on long bags')


def add_compare(sub) -> None:
    """``trms compare``: recorded runs side by side."""
    cp = add_verb(sub, cmd_compare, 'recorded runs side by side')
    cp.add_argument('bags', nargs='+', help='bag directories').completer = complete_bag
    cp.add_argument('--window', default=None, help='T0:T1 in seconds from the first sample')
    cp.add_argument('--json', default=None, help='write the metrics of every bag to this file')
    cp.add_argument('--plots', default=None, help='write overlay PNG figures into this folder')


def add_replay(sub) -> None:
    """``trms replay``: a bag published back, or a node re-run on it."""
    rp = add_verb(sub, cmd_replay, 'publish a bag back, or re-run a node on it')
    rp.add_argument('bag', help='bag directory (or .mcap file)').completer = complete_bag
    rp.add_argument('--rate', type=float, default=1.0, help='replay speed (default 1)')
    rp.add_argument('--topics', nargs='+', default=None, help='topics to replay (default all)')
    rp.add_argument('--rerun', choices=['estimator', 'controller'], default=None,
                    help='node to re-run on the recorded inputs')
    rp.add_argument('--scenario', default=None,
                    help=f'scenario whose node parameters the re-run uses '
                         f'(default {DEFAULT_SCENARIO})')
    rp.add_argument('--law', default=None, help='controller re-run: the law to use')
    rp.add_argument('--source', choices=['observer', 'ured'], default=None,
                    help='estimator re-run: the estimator (default: the scenario\'s, else '
                         'observer)')
    rp.add_argument('--out', default=None, help='output folder (default runs/<time>-replay-..)')
    rp.add_argument('--domain-id', type=int, default=None,
                    help='ROS domain (default $ROS_DOMAIN_ID, or a leased one for --rerun)')
    rp.add_argument('--quiet', action='store_true', help='no progress bar')
