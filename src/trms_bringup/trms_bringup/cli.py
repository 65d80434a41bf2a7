"""The ``trms`` command line.

``trms run [SCENARIO]`` runs a scenario through the ROS graph (each node its own process) and
prints what happened. Errors are one line on stderr with a non-zero exit status.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

from trms_plant.params import ConfigError

from .scenario import DEFAULT_SCENARIO, load_scenario, plant_node_params

EXIT_ERROR = 1
EXIT_USAGE = 2


def _progress(done: int, total: int) -> None:
    width = 30
    frac = done / total if total else 1.0
    bar = '#' * int(frac * width)
    sys.stderr.write(f'\r  [{bar:<{width}}] {100 * frac:5.1f} %  {done}/{total} samples')
    sys.stderr.flush()


def _run_dir(out: str | None, name: str) -> Path:
    if out:
        return Path(out)
    return Path('runs') / f'{time.strftime("%Y%m%d-%H%M%S")}-{name}'


def write_trajectory(path: Path, driver) -> int:
    """CSV of every sample: stamp, measured angles, command, applied voltages, true state."""
    applied = {row[0]: row[1:] for row in driver.applied}
    truth = {row[0]: row[1:] for row in driver.truth}
    commands = {row[0]: row[1:] for row in driver.commands}
    nan7 = (math.nan,) * 7
    with path.open('w', newline='') as fh:
        w = csv.writer(fh)
        w.writerow(['stamp_ns', 'pitch_meas', 'yaw_meas', 'u1_cmd', 'u2_cmd', 'u1_applied',
                    'u2_applied', 'pitch', 'pitch_rate', 'yaw', 'yaw_rate', 'tau1', 'tau2',
                    'cross_reaction'])
        for stamp, psi, phi in driver.measurements:
            w.writerow([stamp, psi, phi, *commands.get(stamp, (math.nan,) * 2),
                        *applied.get(stamp, (math.nan,) * 2), *truth.get(stamp, nan7)])
    return len(driver.measurements)


def _diag_values(driver) -> dict:
    last = driver.last_diagnostics('trms/plant')
    return {kv.key: kv.value for kv in last.values} if last is not None else {}


def cmd_run(args) -> int:
    scn = load_scenario(args.scenario, duration=args.duration)
    if not scn.open_loop:
        raise ConfigError(f'{scn.name}: needs an open_loop voltage profile (closed-loop '
                          'scenarios arrive with the controller node)')
    run_dir = _run_dir(args.out, scn.name)
    run_dir.mkdir(parents=True, exist_ok=True)
    from .graph_launch import GraphError, run_plant_with_driver
    print(f'trms run: {scn.name}: {scn.duration:g} s at {scn.rate_hz:g} Hz, {args.mode}, '
          f'output in {run_dir}', file=sys.stderr)
    try:
        res = run_plant_with_driver(
            plant_node_params(scn, mode=args.mode), lambda k, t, y: scn.voltage(k * scn.dt),
            scn.steps, run_dir, domain_id=args.domain_id,
            progress=None if args.quiet else _progress)
    except GraphError as exc:
        if not args.quiet:
            sys.stderr.write('\n')
        print(f'trms run: error: {exc}', file=sys.stderr)
        return EXIT_ERROR
    if not args.quiet:
        _progress(scn.steps, scn.steps)
        sys.stderr.write('\n')
    d = res.driver
    n = write_trajectory(run_dir / 'trajectory.csv', d)
    diag = _diag_values(d)
    last = d.truth[-1] if d.truth else (0,) + (math.nan,) * 7
    summary = {
        'scenario': scn.name, 'mode': args.mode, 'samples': n,
        'plant_time_s': n * scn.dt, 'wall_time_s': round(res.wall_s, 3),
        'real_time_factor': round(n * scn.dt / res.wall_s, 2) if res.wall_s > 0 else None,
        'final_pitch_rad': last[1], 'final_yaw_rad': last[3],
        'max_abs_pitch_rad': max((abs(r[1]) for r in d.truth), default=math.nan),
        'deadline_misses': int(diag.get('deadline_misses', '0')),
        'faults': (d.last_diagnostics('trms/plant').message
                   if d.last_diagnostics('trms/plant') else 'unknown'),
        'exit_codes': res.exit_codes,
    }
    (run_dir / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    print(f"\n{'quantity':<22}{'value':>16}")
    for key in ('samples', 'plant_time_s', 'wall_time_s', 'real_time_factor', 'final_pitch_rad',
                'final_yaw_rad', 'max_abs_pitch_rad', 'deadline_misses', 'faults'):
        v = summary[key]
        text = f'{v:.4f}' if isinstance(v, float) else str(v)
        print(f'{key:<22}{text:>16}')
    print(f'\ntrajectory: {run_dir / "trajectory.csv"}\nsummary:    {run_dir / "summary.json"}')
    bad = {k: c for k, c in res.exit_codes.items() if c != 0}
    if bad:
        print(f'trms run: error: node exit codes {bad}', file=sys.stderr)
        return EXIT_ERROR
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='trms', description='TRMS ROS 2 control stack.')
    sub = ap.add_subparsers(dest='verb', metavar='VERB')
    run = sub.add_parser('run', help='run a scenario through the ROS graph',
                         description='Run a scenario through the ROS graph: every node its own '
                                     'process, lockstep by default. Without SCENARIO: '
                                     f'{DEFAULT_SCENARIO}.')
    run.add_argument('scenario', nargs='?', default=None,
                     help='scenario name under config/scenarios, or a YAML file')
    run.add_argument('--mode', choices=['lockstep'], default='lockstep',
                     help='timing mode (realtime arrives with the full graph)')
    run.add_argument('--duration', type=float, default=None, help='override the duration (s)')
    run.add_argument('--out', default=None, help='output folder (default runs/<time>-<name>)')
    run.add_argument('--domain-id', type=int, default=None,
                     help='ROS domain for the run (default: a random one, isolated)')
    run.add_argument('--quiet', action='store_true', help='no progress bar')
    run.set_defaults(func=cmd_run)
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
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
