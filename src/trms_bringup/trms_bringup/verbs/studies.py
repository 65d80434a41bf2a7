"""``trms reproduce``, ``trms montecarlo``, ``trms tune`` and ``trms identify``: the studies."""
from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path

from trms_analysis.idrecords import SEGMENT_S

from .common import (EXIT_ERROR, EXIT_USAGE, Progress, add_verb, complete_bag, complete_law,
                     run_folder, study_options)


def cmd_reproduce(args) -> int:
    """``trms reproduce``: the paper's cases in process, into one report.

    Run the paper's simulation cases (4.1 with and without its disturbance, 4.2, 4.3, 4.4.1)
    for SMC, ISMC and TSMC from the true state, the observer and the URED, in process, and
    write report.md (Tables 4 and 6 beside the paper's printed values, the control bounds, a
    verdict per claim) and one figure per case.
    """
    from trms_studies.reproduce import reproduce
    out = run_folder(args.out, 'paper', 'reproduce')
    bar = Progress(0, args.quiet, unit='runs')
    t0 = time.perf_counter()
    path = reproduce(out, quick=args.quick, progress=lambda done, total, what: bar(done, total))
    bar.close()
    print(f'trms reproduce: {time.perf_counter() - t0:.0f} s; report: {path}')
    return 0


def cmd_montecarlo(args) -> int:
    """``trms montecarlo SCENARIO``: the scenario on perturbed plants (batch engine): per law
    the metrics' distribution and the share within the bounds.

    Run a scenario many times on the batch engine, each run on a plant whose parameters are off
    the controller's model, with its own encoder noise (and optionally moved disturbances); per
    law, the distribution of every metric, the share of runs within the control bounds, the
    worst run as a scenario YAML (trms sim reproduces it), a box plot per metric and the p5-p95
    envelope of the angles.
    """
    from trms_studies.montecarlo import Spread, bound_keys, bounds_around, montecarlo
    from ..scenario import study_document
    spread = Spread(perturb=args.perturb, noise_std=args.noise, disturbance=args.disturbance,
                    shift=args.shift,
                    around=bounds_around(args.around) if args.around else ())
    laws = args.law or None
    out = run_folder(args.out, Path(args.scenario).stem, 'montecarlo')
    command = 'trms ' + ' '.join(shlex.quote(a) for a in args.argv)
    bar = Progress(0, args.quiet, unit='runs')
    base = study_document(args.scenario, duration=args.duration, gains=args.gains,
                          source=args.source)
    result = montecarlo(base, laws, args.runs, spread, args.seed, out, args.batch,
                        args.workers, progress=bar, command=command, scheduler=args.scheduler,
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
    """``trms tune SCENARIO --law L``: the law's gains searched over perturbed plants, written
    as a gain file.

    Search a law's gains (bounds: config/tuning.yaml) with differential evolution to minimise
    an objective over a Monte Carlo set of perturbed plants, the control bounds as constraints;
    write the best as a gain file, check it with one nominal run and print the metrics before
    and after.
    """
    from trms_studies.montecarlo import Spread, bound_keys
    from trms_studies.tune import gain_file_text, tune
    from ..scenario import study_document
    spread = Spread(perturb=args.perturb, noise_std=args.noise, disturbance=args.disturbance,
                    shift=args.shift)
    command = 'trms ' + ' '.join(shlex.quote(a) for a in args.argv)
    bar = Progress(0, args.quiet, unit='candidates')
    t0 = time.perf_counter()
    base = study_document(args.scenario, law=args.law, duration=args.duration,
                          gains=args.gains, source=args.source)
    r = tune(base, args.law, args.objective, args.budget, args.runs, spread, args.seed,
             args.batch, args.workers, args.scheduler, progress=bar, command=command,
             integral=args.integral, constraints=bound_keys(args.constraints, '--constraints'))
    wall = time.perf_counter() - t0
    bar.close()
    out = Path(args.out) if args.out else run_folder(None, r['law'], 'tune') / f'{r["law"]}.yaml'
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
    """``trms identify``: the experiments (``--plan``), or the rig's parameters fitted to the
    bags, with the report.

    Fit the model's physical parameters and the rig's imperfections (dead zones, voltage
    offsets, encoder zero, input delay) to the measured angles and applied voltages of recorded
    bags; write params.yaml (a parameter set), rig.yaml (the rig as a plant block, the loop on
    it as controller and estimator blocks), report.md / report.json and figures. --plan writes
    the experiments to record first.
    """
    from trms_analysis.idrecords import IdentificationError
    from trms_studies.identify import identify
    from trms_studies.identify_plan import write_plan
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
    out = Path(args.out) if args.out else run_folder(None, 'rig', 'identify')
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


def add_reproduce(sub) -> None:
    """``trms reproduce``: the paper's cases."""
    rr = add_verb(sub, cmd_reproduce, "the paper's simulation cases, in one report")
    rr.add_argument('--out', default=None,
                    help='output folder (default runs/<time>-reproduce-paper)')
    rr.add_argument('--quick', action='store_true',
                    help='the short form: case 4.3, ISMC, true state only')
    rr.add_argument('--quiet', action='store_true', help='no progress bar')


def add_montecarlo(sub) -> None:
    """``trms montecarlo``: a scenario on perturbed plants."""
    mc = add_verb(sub, cmd_montecarlo,
                  'how often each law meets the bounds on perturbed plants (batch engine)')
    study_options(mc, 'montecarlo', runs=100, batch=250,
                  bounds=('--bounds', 'a run must keep to count as within'))
    mc.add_argument('--law', action='extend', nargs='+', default=None, metavar='LAW',
                    help='law(s) to study: --law smc ismc, or --law repeated (default: the '
                         'scenario\'s)')
    mc.add_argument('--around', default=None, metavar='REPORT',
                    help='an identification\'s report.json: each identified parameter drawn '
                         'within its 95 %% interval instead of --perturb (trms identify)')


def add_tune(sub) -> None:
    """``trms tune``: a law's gains searched."""
    tu = add_verb(sub, cmd_tune, "search a law's gains over perturbed plants")
    study_options(tu, 'tune', runs=8, batch=500,
                  bounds=('--constraints', 'a candidate is penalised for breaking'))
    tu.add_argument('--law', required=True, help='law to tune (smc, ismc, tsmc, sta)'
                    ).completer = complete_law
    tu.add_argument('--objective', default='ITAE + 0.01 * chattering_tv',
                    help='expression over the metrics, each summed over the axes (pitch_X, '
                         'yaw_X: one axis), averaged over the runs (default: %(default)s)')
    tu.add_argument('--budget', type=int, default=200,
                    help='candidate gain sets to try (default 200)')
    tu.add_argument('--integral', action='store_true',
                    help='SMC, TSMC, STA: search the integral term c0 of the surface too (the '
                         'law\'s variant; without it c0 keeps its value, 0 in the paper\'s form)')


def add_identify(sub) -> None:
    """``trms identify``: a rig learnt from its bags."""
    idp = add_verb(sub, cmd_identify, "learn a rig's parameters from recorded bags")
    idp.add_argument('bags', nargs='*', help='bags to fit (directories or .mcap files)'
                     ).completer = complete_bag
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
    idp.add_argument('--segment', type=float, default=SEGMENT_S,
                     help=f'multiple shooting: seconds per segment (default {SEGMENT_S:g})')
    idp.add_argument('--decimate', type=int, default=1,
                     help='samples per integration step of the fit (default 1: the plant\'s '
                          'own step; 2 halves the time and biases the estimate a little)')
    idp.add_argument('--max-iter', type=int, default=40,
                     help='Levenberg-Marquardt iterations at most (default 40)')
    idp.add_argument('--out', default=None,
                     help='output folder (default runs/<time>-identify-rig)')
    idp.add_argument('--quiet', action='store_true', help='no iteration log')
