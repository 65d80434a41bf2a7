"""What the verbs share: exit codes, the progress bar, a run's folder and its report, the
scenario and study options, tab completion."""
from __future__ import annotations

import argparse
import inspect
import sys
import time
from pathlib import Path

from ..scenario import DEFAULT_SCENARIO


EXIT_ERROR = 1


EXIT_USAGE = 2


LONG_BAG_BYTES = 32 * 2 ** 20


# the control bounds of trms reproduce (trms_studies.reproduce.BOUNDS), for the options' help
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
        """End the bar's line (if one was drawn)."""
        if self.shown:
            sys.stderr.write('\n')
            self.shown = False


def run_folder(out: str | None, name: str, verb: str) -> Path:
    """``out``, or ``runs/<time>-<verb>-<name>`` when none is given."""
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


def complete_scenario(prefix, **_):
    """Tab completion of a scenario: the names under config/scenarios, and YAML files."""
    from argcomplete.completers import FilesCompleter
    from trms_common.config import scenario_names
    return ([n for n in scenario_names() if n.startswith(prefix)]
            + list(FilesCompleter(('yaml', 'yml'))(prefix)))


def complete_law(prefix, **_):
    """Tab completion: the laws that start with ``prefix``."""
    from trms_control.laws import LAWS
    return [law for law in LAWS if law.startswith(prefix)]


def complete_bag(prefix, **_):
    """Tab completion: the folders (bags) under ``prefix``."""
    from argcomplete.completers import DirectoriesCompleter
    return list(DirectoriesCompleter()(prefix))


def add_verb(sub, cmd, help: str, name: str | None = None) -> argparse.ArgumentParser:
    """A verb's parser under ``sub``, run by ``cmd``: named after it (``cmd_tune``: ``tune``)
    unless ``name`` is given, its description the command's docstring past the first paragraph
    (the one text of what the verb does, for ``--help`` and the reader of the code)."""
    paragraphs = inspect.cleandoc(cmd.__doc__).split('\n\n', 1)
    p = sub.add_parser(name or cmd.__name__.removeprefix('cmd_'), help=help,
                       description=paragraphs[-1])
    p.set_defaults(func=cmd)
    return p


def scenario_options(p: argparse.ArgumentParser) -> None:
    """The options of a verb that runs one scenario: the scenario, --law, --gains, --duration,
    --out, --quiet."""
    p.add_argument('scenario', nargs='?', default=None,
                   help=f'scenario name under config/scenarios, or a YAML file '
                        f'(default: {DEFAULT_SCENARIO})').completer = complete_scenario
    p.add_argument('--law', default=None,
                   help='override the law (smc, ismc, tsmc, sta)').completer = complete_law
    p.add_argument('--gains', default=None, metavar='FILE',
                   help='a gain file (config/controllers form, e.g. written by trms tune) over '
                        'the default gains')
    p.add_argument('--duration', type=float, default=None, help='override the duration (s)')
    p.add_argument('--out', default=None,
                   help='output folder (default runs/<time>-<verb>-<scenario>)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')


def study_options(p: argparse.ArgumentParser, verb: str, runs: int, batch: int,
                  bounds: tuple) -> None:
    """The options trms montecarlo and trms tune share: the scenario, the draws, the work, and
    the control bounds that judge a run (``bounds``: the option's flag, what a run's breaking
    them means)."""
    p.add_argument('scenario', help='scenario name or YAML path (closed loop)'
                   ).completer = complete_scenario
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
    flag, what = bounds
    p.add_argument(flag, default=ALL_BOUNDS,
                   help=f'the control bounds {what}, comma-separated (default: all of them, '
                        '%(default)s)')
    p.add_argument('--out', default=None, help=f'output (default under runs/<time>-{verb}-..)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
