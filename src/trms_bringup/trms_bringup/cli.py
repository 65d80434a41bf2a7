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
  (``trms_bringup.reproduce``).
- ``trms montecarlo SCENARIO``: the scenario on perturbed plants, many runs on the batch
  engine: per law the metrics' distribution and the share within the bounds
  (``trms_bringup.montecarlo``).
- ``trms tune SCENARIO --law L``: the law's gains searched over a Monte Carlo set, written
  as a gain file (``trms_bringup.tune``); ``--gains FILE`` applies one to run, sim and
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
import shlex
import sys
import time
from pathlib import Path

from trms_common.config import ConfigError

from .scenario import (DEFAULT_SCENARIO, LAYOUTS, load_scenario, plant_node_params,
                       set_device)

EXIT_ERROR = 1
EXIT_USAGE = 2
LONG_BAG_BYTES = 32 * 2 ** 20
# the control bounds of trms reproduce (trms_bringup.reproduce.BOUNDS), for the options' help
ALL_BOUNDS = ('settling_time,overshoot_pct,steady_state_error_pct,chattering_tv,end_error_pct,'
              'u_max')         # trms analyze shows a progress bar above this size


class Progress:
    """A one-line progress bar on stderr (silent when quiet)."""

    def __init__(self, total: int, quiet: bool, unit: str = 'samples', scale: float = 1.0):
        self.total, self.quiet, self.shown = total, quiet, False
        self.unit, self.scale = unit, scale

    def __call__(self, done: int, total: int | None = None) -> None:
        if self.quiet:
            return
        total = total or self.total
        frac = done / total if total else 1.0
        bar = '#' * int(frac * 30)
        sys.stderr.write(f'\r  [{bar:<30}] {100 * frac:5.1f} %  '
                         f'{done / self.scale:.0f}/{total / self.scale:.0f} {self.unit}')
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write('\n')
            self.shown = False


def _run_dir(out: str | None, name: str, verb: str) -> Path:
    if out:
        return Path(out)
    return Path('runs') / f'{time.strftime("%Y%m%d-%H%M%S")}-{verb}-{name}'


def report(scn, data, run_dir: Path, *, verb: str, mode: str, wall: float,
           exit_codes: dict) -> dict:
    """Write trajectory.csv, metrics.json, summary.json; print the table. Returns metrics."""
    from trms_analysis.analyze import write_json
    from trms_analysis.report import format_table, run_metrics
    data.write_csv(run_dir / 'trajectory.csv')
    n = len(data)
    metrics = {}
    ok = data.complete()
    if scn.closed_loop and ok.sum() > 10:
        metrics = run_metrics(data.t[ok], data.angles()[ok], data.reference[ok],
                              data.applied[ok], scn.safety_config().u_max)
        write_json(metrics, run_dir / 'metrics.json')
    plant_time = n / scn.rate_hz
    summary = {
        'scenario': scn.name, 'verb': verb, 'mode': mode,
        'law': scn.controller.get('law') if scn.closed_loop else 'open_loop',
        'samples': n, 'plant_time_s': plant_time, 'wall_time_s': round(wall, 3),
        'real_time_factor': round(plant_time / wall, 2) if wall > 0 else None,
        'exit_codes': exit_codes,
        'final_state': [float(v) for v in data.truth[-1]] if n else [],
    }
    summary.update(data.info)
    write_json(summary, run_dir / 'summary.json')
    title = (f'{scn.name}  ({verb}, {mode}, law {summary["law"]}, {n} samples, '
             f'{plant_time:g} s in {wall:.1f} s wall)')
    if metrics:
        print(format_table(metrics, title))
    else:
        print(title)
        print(f'final pitch {data.truth[-1, 0]:.4f} rad, yaw {data.truth[-1, 2]:.4f} rad')
    faults = data.info.get('plant_diagnostics', {}).get('message')
    if faults:
        print(f'plant: {faults}')
    print(f'\noutput: {run_dir}/ (trajectory.csv, summary.json'
          f'{", metrics.json" if metrics else ""})')
    return metrics


def cmd_run(args) -> int:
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
    run_dir = _run_dir(args.out, scn.name, 'run')
    run_dir.mkdir(parents=True, exist_ok=True)
    from .graph_launch import (GraphError, bag_run_data, run_plant_with_driver,
                               run_rig_with_driver, run_scenario_graph)
    print(f'trms run: {scn.name}: {scn.duration:g} s at {scn.rate_hz:g} Hz, {args.mode}'
          + (f', law {scn.controller["law"]}' if scn.closed_loop else ', open loop')
          + f'; layout {args.layout}, output in {run_dir}', file=sys.stderr)
    if args.live:
        import socket
        with socket.socket() as probe:
            try:
                probe.bind(('127.0.0.1', args.live))
            except OSError as exc:
                print(f'trms run: error: --live {args.live}: {exc.strerror}; choose another '
                      'port (--live PORT)', file=sys.stderr)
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
                                                   live=args.live, part=args.part,
                                                   peer=args.peer)
        else:
            # the profile's time is the sample's index times the period, as the in-process
            # engine's, in both modes (a realtime stamp is the wall clock's)
            period_ns = int(round(1e9 / scn.rate_hz))

            def policy(k, t, y):
                return scn.voltage(k * period_ns * 1e-9, y)
            if scn.on_rig:
                res = run_rig_with_driver(scn, policy, run_dir, domain_id=args.domain_id,
                                          progress=bar, compression=args.compress)
            else:
                res = run_plant_with_driver(
                    plant_node_params(scn, mode=args.mode), policy, scn.steps, run_dir,
                    domain_id=args.domain_id, progress=bar, record=True,
                    compression=args.compress)
            data, codes, wall = (bag_run_data(res.bag, {'mode': args.mode, 'bag': str(res.bag)}),
                                 res.exit_codes, res.wall_s)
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


def cmd_sim(args) -> int:
    scn = load_scenario(args.scenario, law=args.law, gains=args.gains, duration=args.duration)
    run_dir = _run_dir(args.out, scn.name, 'sim')
    run_dir.mkdir(parents=True, exist_ok=True)
    from .engine import Engine
    print(f'trms sim: {scn.name}: {scn.duration:g} s at {scn.rate_hz:g} Hz in process, '
          f'output in {run_dir}', file=sys.stderr)
    eng = Engine(scn)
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


def cmd_analyze(args) -> int:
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
    import os

    from .graph_launch import GraphError
    from .replay_launch import replay_graph
    if args.rate <= 0:
        print('trms replay: error: --rate must be > 0', file=sys.stderr)
        return EXIT_USAGE
    if not Path(args.bag).exists():
        print(f'trms replay: error: {args.bag}: no such bag', file=sys.stderr)
        return EXIT_ERROR
    scn = load_scenario(args.scenario, law=args.law) if args.rerun else None
    run_dir = _run_dir(args.out, Path(args.bag).name, 'replay')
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


def cmd_reproduce(args) -> int:
    from .reproduce import reproduce
    out = _run_dir(args.out, 'paper', 'reproduce')
    bar = Progress(0, args.quiet, unit='runs')
    t0 = time.perf_counter()
    path = reproduce(out, quick=args.quick, progress=lambda done, total, what: bar(done, total))
    bar.close()
    print(f'trms reproduce: {time.perf_counter() - t0:.0f} s; report: {path}')
    return 0


def cmd_montecarlo(args) -> int:
    from .montecarlo import Spread, bound_keys, bounds_around, montecarlo
    spread = Spread(perturb=args.perturb, noise_std=args.noise, disturbance=args.disturbance,
                    shift=args.shift,
                    around=bounds_around(args.around) if args.around else ())
    laws = args.law or None
    out = _run_dir(args.out, Path(args.scenario).stem, 'montecarlo')
    command = 'trms ' + ' '.join(shlex.quote(a) for a in args.argv)
    bar = Progress(0, args.quiet, unit='runs')
    result = montecarlo(args.scenario, laws, args.runs, spread, args.seed, out, args.batch,
                        args.workers, progress=bar, command=command, duration=args.duration,
                        scheduler=args.scheduler, gains=args.gains, source=args.source,
                        bounds=bound_keys(args.bounds))
    bar.close()
    for law, s in result['laws'].items():
        share = s['within_bounds']
        print(f'{law:>5}: {"n/a" if share is None else f"{100 * share:5.1f} %"} of '
              f'{s["runs"]} runs within the bounds; worst run {s["worst_run"]} '
              f'({s["worst_scenario"]})')
    print(f'trms montecarlo: {result["wall_s"]:.0f} s; report: {out / "report.md"}')
    return 0


def cmd_tune(args) -> int:
    from .montecarlo import Spread, bound_keys
    from .tune import gain_file_text, tune
    spread = Spread(perturb=args.perturb, noise_std=args.noise, disturbance=args.disturbance,
                    shift=args.shift)
    command = 'trms ' + ' '.join(shlex.quote(a) for a in args.argv)
    bar = Progress(0, args.quiet, unit='candidates')
    t0 = time.perf_counter()
    r = tune(args.scenario, args.law, args.objective, args.budget, args.runs, spread, args.seed,
             args.batch, args.workers, args.scheduler, args.duration, progress=bar,
             command=command, gains=args.gains, source=args.source, integral=args.integral,
             constraints=bound_keys(args.constraints, '--constraints'))
    wall = time.perf_counter() - t0
    bar.close()
    out = Path(args.out) if args.out else _run_dir(None, r['law'], 'tune') / f'{r["law"]}.yaml'
    out.parent.mkdir(parents=True, exist_ok=True)
    b, a = r['score_before'], r['score_after']
    header = [f'{r["law"]} gains tuned by `{command}`',
              f'({r["evaluations"]} candidates x {r["runs"]} perturbed runs of {r["scenario"]}, '
              f'{wall:.0f} s): objective {r["objective"]}',
              f'score (objective + penalties) {b[0]:.4g} -> {a[0]:.4g}; search bounds: '
              'config/tuning.yaml']
    out.write_text(gain_file_text(r['law'], r['best'], header))
    print(f'trms tune: {r["law"]} on {r["scenario"]}: {r["evaluations"]} candidates in '
          f'{wall:.0f} s')
    print(f'  Monte Carlo score ({r["runs"]} runs): {b[0]:.4g} (objective {b[1]:.4g} + '
          f'penalty {b[2]:.3g}) -> {a[0]:.4g} ({a[1]:.4g} + {a[2]:.3g})')
    from trms_analysis.report import format_table
    for name in ('before', 'after'):
        m = r['nominal'][name]
        print(format_table(m['metrics'], f'nominal run (trms sim), {name}: '
                                         f'{"; ".join(m["failures"] or []) or "within bounds"}'))
    print(f'gain file: {out}  (apply: trms sim {r["scenario"]} --law {r["law"]} --gains {out})')
    return 0


def cmd_identify(args) -> int:
    from trms_analysis.idrecords import IdentificationError
    from .identify import identify, write_plan
    if args.plan:
        if args.bags:
            print('trms identify: error: --plan writes the experiments; give no bags with it',
                  file=sys.stderr)
            return EXIT_USAGE
        out = Path(args.out or 'identification-plan')
        paths = write_plan(out, parameter_set=args.start, fidelity=args.fidelity)
        print(f'trms identify: {len(paths)} experiments in {out}/ (plan: {out / "plan.md"})')
        return 0
    if not args.bags:
        print('trms identify: error: give the bags to fit (or --plan)', file=sys.stderr)
        return EXIT_USAGE
    out = Path(args.out) if args.out else _run_dir(None, 'rig', 'identify')
    command = 'trms ' + ' '.join(shlex.quote(a) for a in args.argv)

    def progress(it, cost):
        if not args.quiet:
            print(f'  iteration {it}: cost {cost:.6g}', file=sys.stderr)
    try:
        rep = identify(args.bags, out, fidelity=args.fidelity, start=args.start,
                       fix=tuple(args.fix or ()), validate=tuple(args.validate or ()),
                       segment_s=args.segment, decimate=args.decimate,
                       max_iter=args.max_iter, progress=progress, command=command)
    except IdentificationError as exc:
        print(f'trms identify: error: {exc}', file=sys.stderr)
        return EXIT_ERROR
    for use, key in (('fit', 'fit_pct'), ('validation', 'validation_fit_pct')):
        for bag, f in rep[key].items():
            print(f'{use:>10} {bag}: ' + ', '.join(f'{a} {v:.2f} %' for a, v in f.items()
                                                   if v is not None))
    held = [n for n, p in rep['parameters'].items() if 'held_because' in p]
    loose = [n for n, p in rep['parameters'].items() if p.get('loosely')]
    print(f'held (not separable, poorly determined or fixed): {", ".join(held) or "none"}')
    if loose:
        print(f'estimated loosely (95 % interval wider than 1 %): {", ".join(loose)}')
    print(f'trms identify: {rep["wall_s"]:.1f} s; parameter set {out / "params.yaml"}, '
          f'rig blocks {out / "rig.yaml"}, report {out / "report.md"}')
    if not rep['converged']:
        print('trms identify: error: the fit did not converge; the report holds the best '
              'iterate, marked as such', file=sys.stderr)
        return EXIT_ERROR
    return 0


def cmd_params(args) -> int:
    from trms_common.parameters import document

    from .container import NODES, node_parameters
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


def _complete_scenario(prefix, **_):
    """Tab completion of a scenario: the names under config/scenarios, and YAML files."""
    from argcomplete.completers import FilesCompleter
    from .scenario import scenario_names
    return ([n for n in scenario_names() if n.startswith(prefix)]
            + list(FilesCompleter(('yaml', 'yml'))(prefix)))


def _complete_law(prefix, **_):
    from trms_control.laws import LAWS
    return [law for law in LAWS if law.startswith(prefix)]


def _complete_bag(prefix, **_):
    from argcomplete.completers import DirectoriesCompleter
    return list(DirectoriesCompleter()(prefix))


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument('scenario', nargs='?', default=None,
                   help=f'scenario name under config/scenarios, or a YAML file '
                        f'(default: {DEFAULT_SCENARIO})').completer = _complete_scenario
    p.add_argument('--law', default=None,
                   help='override the law (smc, ismc, tsmc, sta)').completer = _complete_law
    p.add_argument('--gains', default=None, metavar='FILE',
                   help='a gain file (config/controllers form, e.g. written by trms tune) over '
                        'the default gains')
    p.add_argument('--duration', type=float, default=None, help='override the duration (s)')
    p.add_argument('--out', default=None,
                   help='output folder (default runs/<time>-<verb>-<scenario>)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')


def _study_options(p: argparse.ArgumentParser, verb: str, runs: int, batch: int) -> None:
    """The options trms montecarlo and trms tune share: the scenario, the draws, the work."""
    p.add_argument('scenario', help='scenario name or YAML path (closed loop)'
                   ).completer = _complete_scenario
    p.add_argument('--runs', type=int, default=runs,
                   help=f'perturbed runs (per law, or per candidate) (default {runs})')
    p.add_argument('--perturb', type=float, default=0.2,
                   help='relative bound of each plant parameter\'s uniform draw (default 0.2)')
    p.add_argument('--noise', type=float, default=5e-4,
                   help='encoder noise standard deviation, rad (default 5e-4)')
    p.add_argument('--disturbance', type=float, default=0.0,
                   help='relative bound on each disturbance amplitude (default 0)')
    p.add_argument('--shift', type=float, default=0.0,
                   help='bound on each disturbance instant\'s shift, s (default 0)')
    p.add_argument('--seed', type=int, default=0, help='seed of the draws (default 0)')
    p.add_argument('--duration', type=float, default=None,
                   help='override the scenario\'s duration (s)')
    p.add_argument('--gains', default=None, metavar='FILE',
                   help='a gain file (config/controllers form) over the default gains')
    p.add_argument('--source', default=None,
                   help='the state the controller sees: truth, observer or ured (default: the '
                        'scenario\'s)')
    p.add_argument('--batch', type=int, default=batch,
                   help=f'runs advanced together per batch, the unit of work (default {batch})')
    p.add_argument('--workers', type=int, default=1,
                   help='local worker processes, one batch each at a time (default 1)')
    p.add_argument('--scheduler', default=None, metavar='ADDRESS',
                   help='run the batches on the Dask cluster of this scheduler (e.g. '
                        'tcp://10.0.0.5:8786); its workers need this project installed')
    p.add_argument('--out', default=None, help=f'output (default under runs/<time>-{verb}-..)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')


def _add_run(sub) -> None:
    """``trms run``: a scenario through the ROS graph."""
    run = sub.add_parser('run', help='run a scenario through the ROS graph',
                         description='Run a scenario through the ROS graph: plant, reference and '
                                     'controller nodes (in one container process, or each its '
                                     'own with --layout isolated) and a recorder, on a private '
                                     'ROS domain; print its metrics, computed from the bag.')
    _common(run)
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
    run.set_defaults(func=cmd_run)


def _add_sim(sub) -> None:
    """``trms sim``: a scenario in process."""
    sim = sub.add_parser('sim', help='run a scenario through the in-process engine',
                         description='Run a scenario through the in-process engine (the same '
                                     'core objects, one loop, no ROS); same outputs as run.')
    _common(sim)
    sim.set_defaults(func=cmd_sim)


def _add_analyze(sub) -> None:
    """``trms analyze``: a recorded bag's metrics and figures."""
    an = sub.add_parser('analyze', help='metrics and figures of a recorded bag',
                        description='Per-axis metrics and loop timing of a recorded bag '
                                    '(rosbag2/MCAP directory or .mcap file); recovers what a '
                                    'truncated bag holds.')
    an.add_argument('bag', help='bag directory (or .mcap file)').completer = _complete_bag
    an.add_argument('--window', default=None, help='T0:T1 in seconds from the first sample')
    an.add_argument('--json', default=None, help='write the metrics to this JSON file')
    an.add_argument('--plots', default=None, help='write PNG figures into this folder')
    an.add_argument('--quiet', action='store_true', help='no progress bar on long bags')
    an.set_defaults(func=cmd_analyze)


def _add_compare(sub) -> None:
    """``trms compare``: recorded runs side by side."""
    cp = sub.add_parser('compare', help='recorded runs side by side',
                        description='Metrics of several bags side by side (a Markdown table '
                                    'in the shape of the paper\'s Table 4) and overlay figures.')
    cp.add_argument('bags', nargs='+', help='bag directories').completer = _complete_bag
    cp.add_argument('--window', default=None, help='T0:T1 in seconds from the first sample')
    cp.add_argument('--json', default=None, help='write the metrics of every bag to this file')
    cp.add_argument('--plots', default=None, help='write overlay PNG figures into this folder')
    cp.set_defaults(func=cmd_compare)


def _add_replay(sub) -> None:
    """``trms replay``: a bag published back, or a node re-run on it."""
    rp = sub.add_parser('replay', help='publish a bag back, or re-run a node on it',
                        description='Publish a recorded bag back at the recorded pace (times '
                                    '--rate) with /clock. With --rerun, re-run the estimator '
                                    'or the controller on the recorded inputs (private ROS '
                                    'domain), record its outputs into a new bag and compare '
                                    'them with the original ones.')
    rp.add_argument('bag', help='bag directory (or .mcap file)').completer = _complete_bag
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
    rp.set_defaults(func=cmd_replay)


def _add_reproduce(sub) -> None:
    """``trms reproduce``: the paper's cases."""
    rr = sub.add_parser('reproduce', help='the paper\'s simulation cases, in one report',
                        description='Run the paper\'s simulation cases (4.1 with and without '
                                    'its disturbance, 4.2, 4.3, 4.4.1) for SMC, ISMC and TSMC '
                                    'from the true state, the observer and the URED, in '
                                    'process, and write report.md (Tables 4 and 6 beside the '
                                    'paper\'s printed values, the control bounds, a verdict '
                                    'per claim) and one figure per case.')
    rr.add_argument('--out', default=None,
                    help='output folder (default runs/<time>-reproduce-paper)')
    rr.add_argument('--quick', action='store_true',
                    help='the short form: case 4.3, ISMC, true state only')
    rr.add_argument('--quiet', action='store_true', help='no progress bar')
    rr.set_defaults(func=cmd_reproduce)


def _add_montecarlo(sub) -> None:
    """``trms montecarlo``: a scenario on perturbed plants."""
    mc = sub.add_parser('montecarlo', help='how often each law meets the bounds on perturbed '
                                           'plants (batch engine)',
                        description='Run a scenario many times on the batch engine, each run '
                                    'on a plant whose parameters are off the controller\'s '
                                    'model, with its own encoder noise (and optionally moved '
                                    'disturbances); per law, the distribution of every metric, '
                                    'the share of runs within the control bounds, the worst '
                                    'run as a scenario YAML (trms sim reproduces it), a box plot '
                                    'per metric and the p5-p95 envelope of the angles.')
    _study_options(mc, 'montecarlo', runs=100, batch=250)
    mc.add_argument('--law', action='extend', nargs='+', default=None, metavar='LAW',
                    help='law(s) to study: --law smc ismc, or --law repeated (default: the '
                         'scenario\'s)')
    mc.add_argument('--around', default=None, metavar='REPORT',
                    help='an identification\'s report.json: each identified parameter drawn '
                         'within its 95 %% interval instead of --perturb (trms identify)')
    mc.add_argument('--bounds', default=ALL_BOUNDS,
                    help='the control bounds a run must keep to count as within, comma-'
                         'separated (default: all of them, %(default)s)')
    mc.set_defaults(func=cmd_montecarlo)


def _add_tune(sub) -> None:
    """``trms tune``: a law's gains searched."""
    tu = sub.add_parser('tune', help='search a law\'s gains over perturbed plants',
                        description='Search a law\'s gains (bounds: config/tuning.yaml) with '
                                    'differential evolution to minimise an objective over a '
                                    'Monte Carlo set of perturbed plants, the control bounds as '
                                    'constraints; write the best as a gain file, check it '
                                    'with one nominal run and print the metrics before and '
                                    'after.')
    _study_options(tu, 'tune', runs=8, batch=500)
    tu.add_argument('--law', required=True, help='law to tune (smc, ismc, tsmc, sta)'
                    ).completer = _complete_law
    tu.add_argument('--objective', default='ITAE + 0.01 * chattering_tv',
                    help='expression over the metrics, each summed over the axes (pitch_X, '
                         'yaw_X: one axis), averaged over the runs (default: %(default)s)')
    tu.add_argument('--budget', type=int, default=200,
                    help='candidate gain sets to try (default 200)')
    tu.add_argument('--constraints', default=ALL_BOUNDS,
                    help='the control bounds a candidate is penalised for breaking, comma-'
                         'separated (default: all of them, %(default)s)')
    tu.add_argument('--integral', action='store_true',
                    help='SMC, TSMC, STA: search the integral term c0 of the surface too (the '
                         'law\'s variant; without it c0 keeps its value, 0 in the paper\'s form)')
    tu.set_defaults(func=cmd_tune)


def _add_identify(sub) -> None:
    """``trms identify``: a rig learnt from its bags."""
    idp = sub.add_parser('identify', help='learn a rig\'s parameters from recorded bags',
                         description='Fit the model\'s physical parameters and the rig\'s '
                                     'imperfections (dead zones, voltage offsets, encoder zero, '
                                     'input delay) to the measured angles and applied voltages '
                                     'of recorded bags; write params.yaml (a parameter set), '
                                     'rig.yaml (the rig as a plant block, the loop on it as '
                                     'controller and estimator blocks), report.md / '
                                     'report.json and '
                                     'figures. --plan writes the experiments to record first.')
    idp.add_argument('bags', nargs='*', help='bags to fit (directories or .mcap files)'
                     ).completer = _complete_bag
    idp.add_argument('--plan', action='store_true',
                     help='write the excitation scenarios (and plan.md) into --out instead')
    idp.add_argument('--fidelity', choices=['seed', 'full'], default='full',
                     help='the model to fit (default full)')
    idp.add_argument('--start', default='feedback_33_949',
                     help='parameter set to start from and to hold what the data cannot tell '
                          '(default feedback_33_949)')
    idp.add_argument('--fix', nargs='+', default=None, metavar='NAME',
                     help='parameters held at --start\'s values')
    idp.add_argument('--validate', nargs='+', default=None, metavar='BAG',
                     help='bags not fitted, for the validation fit')
    idp.add_argument('--segment', type=float, default=1.0,
                     help='multiple shooting: seconds per segment (default 1)')
    idp.add_argument('--decimate', type=int, default=1,
                     help='samples per integration step of the fit (default 1: the plant\'s '
                          'own step; 2 halves the time and biases the estimate a little)')
    idp.add_argument('--max-iter', type=int, default=40,
                     help='Levenberg-Marquardt iterations at most (default 40)')
    idp.add_argument('--out', default=None,
                     help='output folder (default runs/<time>-identify-rig)')
    idp.add_argument('--quiet', action='store_true', help='no iteration log')
    idp.set_defaults(func=cmd_identify)


def _add_params(sub) -> None:
    """``trms params``: a node's parameters."""
    pa = sub.add_parser('params', help='a node\'s parameters as a documented YAML',
                        description='Print a node\'s parameters with their defaults, units, '
                                    'accepted values and whether they may change live: a '
                                    '--params-file that changes nothing, to copy and edit.')
    pa.add_argument('node', help='plant, bridge, reference, estimator, controller, recorder or '
                                 'replay')
    pa.set_defaults(func=cmd_params)


# One function per verb, in the order ``trms --help`` lists them.
VERBS = (_add_run, _add_sim, _add_analyze, _add_compare, _add_replay, _add_reproduce,
         _add_montecarlo, _add_tune, _add_identify, _add_params)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='trms', description='TRMS ROS 2 control stack.')
    sub = ap.add_subparsers(dest='verb', metavar='VERB')
    for add in VERBS:
        add(sub)
    return ap


def main(argv=None) -> int:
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
