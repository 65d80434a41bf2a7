"""``trms run`` (the scenario through the ROS graph) and ``trms sim`` (in process)."""
from __future__ import annotations

import sys
import time

from trms_common.config import ConfigError

from ..graph_spec import LAYOUTS, plant_node_params, set_device
from ..scenario import load_scenario
from .common import (EXIT_ERROR, EXIT_USAGE, Progress, add_verb, report, run_folder,
                     scenario_options)


def cmd_run(args) -> int:
    """``trms run [SCENARIO]``: the scenario through the ROS graph, recorded and analysed from
    its bag.

    Run a scenario through the ROS graph: plant, reference and controller nodes (in one
    container process, or each its own with --layout isolated) and a recorder, on a private ROS
    domain; print its metrics, computed from the bag.
    """
    scn = load_scenario(args.scenario, law=args.law, gains=args.gains, duration=args.duration)
    if args.mode is None:
        args.mode = 'realtime' if scn.on_rig else 'lockstep'
    if args.device is not None:
        try:
            set_device(scn, args.device)
        except ConfigError as exc:
            print(f'trms run: error: --{exc}', file=sys.stderr)
            return EXIT_USAGE
    if args.part != 'all' and not scn.closed_loop:
        print('trms run: error: --part splits a closed-loop graph; this scenario is open loop',
              file=sys.stderr)
        return EXIT_USAGE
    if args.max_bag_size < 0 or args.max_bag_duration < 0:
        print('trms run: error: --max-bag-size, --max-bag-duration: expected >= 0 (0: no '
              'split)', file=sys.stderr)
        return EXIT_USAGE
    run_dir = run_folder(args.out, scn.name, 'run')
    run_dir.mkdir(parents=True, exist_ok=True)
    from ..graph_launch import GraphError, run_scenario_graph
    print(f'trms run: {scn.name}: {scn.duration:g} s at {scn.rate_hz:g} Hz, {args.mode}'
          + (f', law {scn.controller["law"]}' if scn.closed_loop else ', open loop')
          + f'; layout {args.layout}, output in {run_dir}', file=sys.stderr)
    if args.live:
        busy = _port_busy(args.live)
        if busy:
            print(f'trms run: error: --live {args.live}: {busy}; choose another port (--live '
                  'PORT)', file=sys.stderr)
            return EXIT_USAGE
        print(f'trms run: live view on ws://localhost:{args.live} (Foxglove: Open connection, '
              'Foxglove WebSocket; layout config/foxglove/trms.json)', file=sys.stderr)
    bar = Progress(scn.steps, args.quiet)
    try:
        if scn.closed_loop:
            data, codes, wall = run_scenario_graph(scn, run_dir, mode=args.mode,
                                                   layout=args.layout,
                                                   domain_id=args.domain_id, progress=bar,
                                                   compression=args.compress,
                                                   split=_split(args),
                                                   live=args.live, part=args.part,
                                                   peer=args.peer)
        else:
            data, codes, wall = _open_loop(scn, args, run_dir, bar)
    except GraphError as exc:
        bar.close()
        print(f'trms run: error: {exc} (logs in {run_dir / "logs"})', file=sys.stderr)
        return EXIT_ERROR
    bar(scn.steps)
    bar.close()
    if data is None:                # the rig side of a split graph: the control side reports
        bad = {k: c for k, c in codes.items() if c != 0}
        print(f'trms run: rig side done in {wall:.1f} s; exit codes {codes} (the run\'s bag '
              'and metrics are on the control side)', file=sys.stderr)
        return EXIT_ERROR if bad else 0
    bag_path = data.info.get('bag')
    report(scn, data, run_dir, verb='run', mode=args.mode, wall=wall, exit_codes=codes)
    if bag_path:
        from trms_analysis.analyze import timing_table
        print(f'\ntiming (from the bag)\n{timing_table(data.info["timing"])}')
        print(f'bag: {bag_path} (analysed from it; trms analyze {bag_path} --plots DIR)')
    bad = {k: c for k, c in codes.items() if c != 0}
    if bad:
        print(f'trms run: error: node exit codes {bad} (logs in {run_dir / "logs"})',
              file=sys.stderr)
        return EXIT_ERROR
    return 0


def _split(args) -> dict:
    """The recorder's split parameters from ``--max-bag-size`` and ``--max-bag-duration``."""
    return {'max_bag_size': int(args.max_bag_size),
            'max_bag_duration': float(args.max_bag_duration)}


def _port_busy(port: int) -> str:
    """Why the live view cannot listen on ``port`` ('' if it can)."""
    import socket
    with socket.socket() as probe:
        try:
            probe.bind(('127.0.0.1', port))
        except OSError as exc:
            return exc.strerror or str(exc)
    return ''


def _open_loop(scn, args, run_dir, bar) -> tuple:
    """An open-loop scenario's run, driven sample by sample from this process and recorded:
    (RunData from the bag, exit codes, wall seconds)."""
    from ..graph_launch import bag_run_data, run_plant_with_driver, run_rig_with_driver
    # the profile's time is the sample's index times the period, as the in-process engine's,
    # in both modes (a realtime stamp is the wall clock's)
    period_ns = int(round(1e9 / scn.rate_hz))

    def policy(k, t, y):
        return scn.voltage(k * period_ns * 1e-9, y)
    if scn.on_rig:
        res = run_rig_with_driver(scn, policy, run_dir, domain_id=args.domain_id, progress=bar,
                                  compression=args.compress, split=_split(args))
    else:
        res = run_plant_with_driver(plant_node_params(scn, mode=args.mode), policy, scn.steps,
                                    run_dir, domain_id=args.domain_id, progress=bar,
                                    record=True, compression=args.compress,
                                    split=_split(args))
    return (bag_run_data(res.bag, {'mode': args.mode, 'bag': str(res.bag)}), res.exit_codes,
            res.wall_s)


def cmd_sim(args) -> int:
    """``trms sim [SCENARIO]``: the scenario through the in-process engine, the same outputs as
    ``trms run``.

    Run a scenario through the in-process engine (the same core objects, one loop, no ROS);
    same outputs as run.
    """
    scn = load_scenario(args.scenario, law=args.law, gains=args.gains, duration=args.duration)
    run_dir = run_folder(args.out, scn.name, 'sim')
    run_dir.mkdir(parents=True, exist_ok=True)
    from trms_engines.engine import Engine
    print(f'trms sim: {scn.name}: {scn.duration:g} s at {scn.rate_hz:g} Hz in process, '
          f'output in {run_dir}', file=sys.stderr)
    eng = Engine(scn.config)
    bar = Progress(scn.steps, args.quiet)
    every = max(1, scn.steps // 20)
    hooks = {k: (lambda e, k: bar(k)) for k in range(0, scn.steps, every)}
    t0 = time.perf_counter()
    result = eng.run(hooks=hooks)
    wall = time.perf_counter() - t0
    bar(scn.steps)
    bar.close()
    data = result.run_data(eng.period_ns, {'mode': 'in-process'})
    report(scn, data, run_dir, verb='sim', mode='in-process', wall=wall, exit_codes={})
    return 0


def add_run(sub) -> None:
    """``trms run``: a scenario through the ROS graph."""
    run = add_verb(sub, cmd_run, 'run a scenario through the ROS graph')
    scenario_options(run)
    run.add_argument('--mode', choices=['lockstep', 'realtime'], default=None,
                     help='lockstep (plant owns /clock, reproducible) or realtime (1 kHz wall); '
                          'default lockstep, realtime for a scenario with a bridge')
    run.add_argument('--layout', choices=list(LAYOUTS), default='container',
                     help='container (default: the control graph in one process, the recorder '
                          'in it) or isolated (a process per node)')
    run.add_argument('--domain-id', type=int, default=None,
                     help='ROS domain for the run (default: a free one, leased for the run)')
    run.add_argument('--compress', nargs='?', const='zstd', default='none',
                     choices=['none', 'zstd', 'lz4'],
                     help='compress the bag\'s chunks (--compress alone: zstd; default none)')
    run.add_argument('--max-bag-size', type=int, default=0, metavar='BYTES',
                     help='split the bag into a new file once one holds this many bytes, as '
                          'ros2 bag record does (default 0: no split)')
    run.add_argument('--max-bag-duration', type=float, default=0.0, metavar='SECONDS',
                     help='split the bag into a new file once one spans this long (default 0: '
                          'no split)')
    run.add_argument('--device', choices=['python', 'firmware'], default=None,
                     help='an emulated rig\'s device logic: the emulator\'s own (python) or '
                          'the reference firmware\'s C core (firmware)')
    run.add_argument('--part', choices=['all', 'rig', 'control'], default='all',
                     help='one host\'s side of a graph split across two: rig (the plant or '
                          'bridge, and the device emulator) or control (the rest, and the '
                          'recorder); both with the same --domain-id')
    run.add_argument('--peer', default=None, metavar='ADDR',
                     help='the other host of a split graph (its IP address): found by '
                          'unicast, every message over UDP (config/fastdds_udp.xml)')
    run.add_argument('--live', nargs='?', type=int, const=8765, default=0, metavar='PORT',
                     help='serve the run to Foxglove on ws://localhost:PORT while it runs '
                          '(default port 8765); layout: config/foxglove/trms.json')


def add_sim(sub) -> None:
    """``trms sim``: a scenario in process."""
    sim = add_verb(sub, cmd_sim, 'run a scenario through the in-process engine')
    scenario_options(sim)
