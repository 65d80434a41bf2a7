"""Identification against a known truth: seeded rigs that are not the model, learnt from the
plan's bags, judged afterwards.

Usage: .venv/bin/python bench/identify.py [--rigs 10] [--seed 0] [--in-process] [--control]
       [--tune-budget N] [--rig-path] [--reuse | --refit] [--segment S] [--out DIR]
       [--draws K]

Each rig: the full-fidelity plant on the Feedback 33-949 set with every parameter multiplied
by a seeded factor in [0.8, 1.2], the plan's noise and 4096-count encoders, a dead zone up to
0.2 V and a voltage offset up to +-0.05 V per rotor, an encoder zero offset up to +-0.05 rad
per axis, an input delay of 0-2 periods. The plan's six experiments are recorded through the
ROS graph (``trms run``, lockstep; ``--in-process``: the in-process engine, no bags, for a
quick look), ``trms identify`` fits the three ``id_*`` bags and validates on the three
``val_*``, and only then is the estimate compared with the rig's truth: each identified
combination's error and whether its 95 % interval holds the truth, the imperfections' errors,
and the free-run fit of two further open-loop experiments of random shape (in process), beside
the same free run with the rig's own parameters (what the experiment allows a model).
``--control``: case 4.3 on the rig, the controller and the observer on the identified set,
ISMC with the shipped gains (and the same with the nominal Feedback set beside it), and, with
``--tune-budget N``, TSMC with its integral term and the gains ``trms tune`` finds on the
identified model. ``--rig-path``: the plan recorded through the bridge and the device emulator
(realtime, the emulator simulating the rig), and with ``--control`` case 4.3 run that way too,
judged on the measured angles. Prints JSON: per rig and a summary. ``--draws K``: the
intervals' honesty instead, each rig's plan under K noise draws of its own (in process),
every error in standard deviations of its estimate.
"""
import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from trms_analysis import identification as idf
from trms_analysis.idrecords import IdentificationError, make_record
from trms_engines.engine import Engine
from trms_studies.identify import free_run_fit, identify, identify_records
from trms_studies.identify_plan import GUARD, PLAN, plan_scenarios, write_plan
from trms_studies.reproduce import bound_failures
from trms_bringup.scenario import load_scenario, scenario_from_mapping, scenario_mapping
from trms_bridge.calibration import AxisCalibration
from trms_plant.params import PARAMETER_NAMES


# Each rig's six experiments draw their noise from seeds of their own (rig s: 10 (s + 1) ...
# 10 (s + 1) + 5): rigs that shared one noise realization would judge the intervals' coverage
# on one draw of the noise ten times over.
NOISE_SEED = 10


def draw_rig(seed: int) -> tuple:
    """(plant keys of the rig, the truth of every unknown)."""
    g = np.random.default_rng(1000 + seed)
    pert = {n: float(g.uniform(-0.2, 0.2)) for n in PARAMETER_NAMES}
    imp = {'dead_zone': [float(g.uniform(0.0, 0.2)) for _ in range(2)],
           'voltage_offset': [float(g.uniform(-0.05, 0.05)) for _ in range(2)],
           'encoder_offset': [float(g.uniform(-0.05, 0.05)) for _ in range(2)],
           'input_delay': int(g.integers(0, 3))}
    plant = dict(perturbation=pert, **imp)
    base = load_scenario('rig_model_full').plant_config().params      # the Feedback set
    truth = {n: getattr(base, n) * (1.0 + pert[n]) for n in PARAMETER_NAMES}
    truth.update(dead_zone_main=imp['dead_zone'][0], dead_zone_tail=imp['dead_zone'][1],
                 voltage_offset_main=imp['voltage_offset'][0],
                 voltage_offset_tail=imp['voltage_offset'][1],
                 encoder_offset_pitch=imp['encoder_offset'][0],
                 input_delay=float(imp['input_delay']))
    return plant, truth


def record_in_process(data: dict):
    scn = scenario_from_mapping(data)
    e = Engine(scn.config)
    r = e.run()
    stamps = np.arange(len(r.t), dtype=np.int64) * e.period_ns
    return make_record(scn.name, stamps, r.measurement, r.applied)


def random_shapes(plant: dict, seed: int) -> list:
    """Two open-loop experiments of random shape (pitch with yaw locked, yaw with pitch
    locked), 20 s each, within the envelope."""
    g = np.random.default_rng(5000 + seed)
    base = plan_scenarios(plant=plant)
    out = []
    for name, locked, rotor in (('shape_pitch', 'yaw', 'main'), ('shape_yaw', 'pitch', 'tail')):
        comps = []
        if rotor == 'main':         # a staircase of random levels under the multisine
            comps.append({'kind': 'steps', 't0': 1.0, 'dwell': float(g.uniform(1.5, 4.0)),
                          'levels': [float(v) for v in g.uniform(-1.3, 1.5, 5)]})
        comps.append({'kind': 'multisine', 't0': 1.0, 'amplitude': float(g.uniform(0.5, 0.9)),
                      'f_min': float(g.uniform(0.05, 0.2)), 'f_max': float(g.uniform(0.8, 2.5)),
                      'components': int(g.integers(3, 12))})
        if rotor == 'tail':         # a PRBS of random level and bit under it: the yaw moves
            comps.append({'kind': 'prbs', 't0': 1.0, 'amplitude': float(g.uniform(0.6, 1.0)),
                          'bit': float(g.uniform(0.4, 1.2)), 'seed': int(g.integers(1000)),
                          't1': 20.0})
        profile = {rotor: comps}
        if rotor == 'tail':
            profile['guard'] = GUARD
        data = dict(base['val_pitch' if rotor == 'main' else 'val_yaw'], name=name,
                    duration=20.0, open_loop=profile)
        data['plant'] = dict(data['plant'], locked=locked)
        out.append(record_in_process(data))
    return out


def judge(rep: dict, truth: dict) -> dict:
    """Errors of what the report calls identifiable, and whether the interval holds it."""
    out = {}
    for n, p in rep['parameters'].items():
        if not p['identifiable'] and not p.get('loosely'):
            continue
        if n in idf.IMPERFECTIONS:
            t, e = truth[n], p['estimate']
            err = round(e) - t if n == 'input_delay' else e - t
            out[n] = {'error': err, 'inside_ci95': p['ci95'][0] <= t <= p['ci95'][1],
                      'identifiable': p['identifiable'],
                      'sigmas': sigmas(e - t, *p['ci95'])}
            continue
        combo = {k: int(v) if float(v).is_integer() else v for k, v in p['exponents'].items()}
        t = idf.combination_value(combo, truth)
        est_values = {k: rep['parameters'][k]['estimate'] for k in combo}
        e = idf.combination_value(combo, est_values)
        # the interval of the combination: the parameter's, times the held factors
        lo, hi = sorted(c * e / p['estimate'] for c in p['ci95'])
        out[n] = {'combination': p['combination'], 'error_pct': 100.0 * (e / t - 1.0),
                  'inside_ci95': lo <= t <= hi, 'identifiable': p['identifiable'],
                  'sigmas': sigmas(e - t, lo, hi)}
    return out


def sigmas(error: float, lo: float, hi: float) -> float | None:
    """An error in standard deviations of its estimate (the 95 % interval's half-width over
    1.96)."""
    return 1.96 * 2.0 * error / (hi - lo) if hi > lo else None


def noise_draws(seed: int, draws: int, work: Path) -> dict:
    """The intervals' honesty on one rig: its plan recorded in process under ``draws`` noise
    draws of their own (seeds 7000 + 10 d ...), each identified and judged. Honest 95 %
    intervals leave errors of rms 1 standard deviation and 5 % of the truths outside."""
    plant, truth = draw_rig(seed)
    zs = []
    for d in range(draws):
        scns = plan_scenarios(plant=plant, seed=7000 + 10 * d)
        recs = {n: record_in_process(x) for n, x in scns.items() if n.startswith('id_')}
        rep = identify_records(list(recs.values()), work / f'rig{seed}_draw{d}')
        zs.append({n: e['sigmas'] for n, e in judge(rep, truth).items()
                   if n != 'input_delay' and e['sigmas'] is not None})
    flat = np.array([z for row in zs for z in row.values()])
    return {'rig': seed, 'draws': draws, 'sigmas': zs,
            'rms_sigmas': float(np.sqrt(np.mean(flat ** 2))),
            'outside_ci95_pct': float(100.0 * np.mean(np.abs(flat) > 1.96)),
            'outside_per_draw': [sum(abs(z) > 1.96 for z in row.values()) for row in zs]}


def control(rig_plant: dict, ident_dir: Path | None, law: str, gains: str | None = None,
            integral: bool = False) -> dict:
    """Case 4.3 on the rig, controller and observer on the identified set (None: the
    nominal Feedback set): the bounds' failures."""
    scn = load_scenario('case43_step', law=law, gains=gains)
    d = scenario_mapping(scn)
    plant = dict(rig_plant)
    if ident_dir:
        # the loop as the workflow closes it: rig.yaml's controller and estimator blocks
        # (the identified set, its actuator compensated and modelled), and the identified
        # pitch zero entered into the rig's calibration (the bridge's pitch offset), as a
        # lab does: what is left is the identification's error
        found = yaml.safe_load((ident_dir / 'rig.yaml').read_text())
        plant['encoder_offset'] = [rig_plant['encoder_offset'][0]
                                   - found['plant']['encoder_offset'][0], 0.0]
        d['controller'] = dict(d['controller'], **found['controller'])
        d['estimator'] = found['estimator']
    else:
        plant['encoder_offset'] = [0.0, 0.0]     # a rig calibrated at rest otherwise
        d['controller'] = dict(d['controller'], source='observer', model_fidelity='full',
                               parameter_set='feedback_33_949')
        d['estimator'] = {'model_fidelity': 'full', 'parameter_set': 'feedback_33_949'}
    d['plant'] = dict(parameter_set='feedback_33_949', fidelity='full', counts_per_turn=4096,
                      noise_std=0.0005, **plant)
    r = Engine(scenario_from_mapping(d).config).run()
    fails = bound_failures(r, 1.0, (0.2, 0.5))
    return {'within_bounds': not fails, 'failures': fails}


def on_rig_path(d: dict) -> dict:
    """A scenario mapping moved onto the rig path: the bridge and the device emulator (which
    simulates the scenario's plant block), realtime, the encoders zeroed at rest as a lab's
    bridge does (``rig_emulated_step``'s bridge block)."""
    return dict(d, bridge=load_scenario('rig_emulated_step').bridge)


def zeroed_at_rest(offset: float, counts_per_turn: int = 4096) -> float:
    """The pitch encoder's offset as a rig-path bag holds it: the bridge zeroes the encoder at
    rest (the beam hanging at 0) on the count the device shows there
    (:meth:`trms_bridge.calibration.AxisCalibration.counts`), so what is left of the offset is
    its part below a count."""
    encoder = AxisCalibration(counts_per_turn)
    return offset - encoder.counts(offset) * encoder.rad_per_count


def control_on_rig_path(rig_plant: dict, ident_dir: Path, law: str, work: Path) -> dict:
    """Case 4.3 through the bridge and the emulator simulating the rig, the loop as
    rig.yaml closes it: the bounds' failures, judged on the measured angles (a rig's bag
    has no true state)."""
    from types import SimpleNamespace
    from trms_analysis.bag import read_bag, run_data
    found = yaml.safe_load((ident_dir / 'rig.yaml').read_text())
    d = scenario_mapping(load_scenario('case43_step', law=law))
    d['plant'] = dict(parameter_set='feedback_33_949', fidelity='full', counts_per_turn=4096,
                      noise_std=0.0005, **rig_plant)
    d['controller'] = dict(d['controller'], **found['controller'])
    d['estimator'] = found['estimator']
    path = work / f'case43_{law}_rig_path.yaml'
    path.write_text(yaml.safe_dump(on_rig_path(d), sort_keys=False))
    run = work / path.stem
    shutil.rmtree(run, ignore_errors=True)          # this bench's own run of an earlier call
    subprocess.run([sys.executable, '-m', 'trms_bringup.cli', 'run', str(path), '--out',
                    str(run), '--quiet'], check=True, capture_output=True)
    data = run_data(read_bag(run / 'bag'))
    y = data.measurement
    truth = np.zeros((len(data), 7))
    truth[:, 0], truth[:, 2] = y[:, 0], y[:, 1]
    fails = bound_failures(SimpleNamespace(t=data.t, truth=truth, command=data.command), 1.0,
                           (0.2, 0.5))
    return {'within_bounds': not fails, 'failures': fails}


def tuned_tsmc(ident_dir: Path, budget: int, work: Path) -> str:
    """The gain file ``trms tune`` writes for TSMC with its integral term on case 4.3 with
    the identified model as the plant (its set and imperfections, ``rig.yaml``), the
    controller and the observer on the identified set, perturbed by +-5 %; the search
    starts from the gains shipped for the full Feedback model (``rig_model_full``)."""
    found = yaml.safe_load((ident_dir / 'rig.yaml').read_text())
    d = scenario_mapping(load_scenario('case43_step', law='tsmc'))
    start = load_scenario('rig_model_full').controller['gains']['tsmc']
    d['controller']['gains'] = dict(d['controller'].get('gains') or {}, tsmc=start)
    # the identified rig, calibrated (its pitch zero in the bridge's calibration), and the
    # loop on it as rig.yaml closes it
    d['plant'] = dict(found['plant'], counts_per_turn=4096, noise_std=0.0005,
                      encoder_offset=[0.0, 0.0])
    d['controller'] = dict(d['controller'], **found['controller'])
    d['estimator'] = found['estimator']
    path = work / 'tune_case43.yaml'
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    out = work / 'tsmc.yaml'
    subprocess.run([sys.executable, '-m', 'trms_bringup.cli', 'tune', str(path), '--law', 'tsmc',
                    '--integral', '--budget', str(budget), '--runs', '8', '--perturb', '0.05',
                    '--out', str(out), '--quiet'], check=True, capture_output=True)
    return str(out)


def one_rig(seed: int, work: Path, graph: bool, with_control: bool, tune_budget: int,
            reuse: bool = False, rig_path: bool = False, refit: bool = False,
            segment_s: float | None = None) -> dict:
    plant, truth = draw_rig(seed)
    rig = work / f'rig{seed}'
    t0 = time.perf_counter()
    done = rig / 'identified' / 'report.json'
    reused = reuse and done.is_file()        # recorded and identified by an earlier call
    recorded = refit and all((rig / n / 'bag').is_dir() for n, *_ in PLAN)
    seg = {} if segment_s is None else {'segment_s': segment_s}
    record_s = t1 = 0.0
    if reused:
        rep = json.loads(done.read_text())
    elif recorded:                          # the bags of an earlier call, fitted again
        t1 = time.perf_counter()
        bags = {n: rig / n / 'bag' for n, *_ in PLAN}
        rep = identify([bags[n] for n, *_ in PLAN if n.startswith('id_')], rig / 'identified',
                       validate=[bags[n] for n, *_ in PLAN if n.startswith('val')], **seg)
    elif graph:
        paths = write_plan(rig / 'plan', plant=plant, seed=NOISE_SEED * (seed + 1))
        if rig_path:
            for p in paths:
                p.write_text(yaml.safe_dump(on_rig_path(yaml.safe_load(p.read_text())),
                                            sort_keys=False))
        bags = {}
        for p in paths:
            subprocess.run([sys.executable, '-m', 'trms_bringup.cli', 'run', str(p), '--out',
                            str(rig / p.stem), '--quiet'], check=True, capture_output=True)
            bags[p.stem] = rig / p.stem / 'bag'
        record_s = time.perf_counter() - t0
        t1 = time.perf_counter()
        rep = identify([bags[n] for n, *_ in PLAN if n.startswith('id_')], rig / 'identified',
                       validate=[bags[n] for n, *_ in PLAN if n.startswith('val')], **seg)
    else:
        scns = plan_scenarios(plant=plant, seed=NOISE_SEED * (seed + 1))
        recs = {n: record_in_process(d) for n, d in scns.items()}
        record_s = time.perf_counter() - t0
        t1 = time.perf_counter()
        rep = identify_records([recs[n] for n in recs if n.startswith('id_')],
                               rig / 'identified',
                               validate=[recs[n] for n in recs if n.startswith('val')], **seg)
    ident_s = 0.0 if reused else time.perf_counter() - t1
    values = {n: p['estimate'] for n, p in rep['parameters'].items()}
    judged = truth
    if rig_path:
        # the bags' pitch zero is the bridge's: the truth judged in that frame, and the
        # in-process shapes (the plant's own zero) run with the identified offset moved back
        # by the bridge's zero
        zero = truth['encoder_offset_pitch'] - zeroed_at_rest(truth['encoder_offset_pitch'])
        judged = dict(truth, encoder_offset_pitch=truth['encoder_offset_pitch'] - zero)
        values = dict(values, encoder_offset_pitch=values['encoder_offset_pitch'] + zero)
    shapes, ceiling = {}, {}
    try:
        for r in random_shapes(plant, seed):
            fits, *_ = free_run_fit(r, values, 'full', 1.0, 1)
            shapes[r.name] = fits
            # the same free run with the rig's own parameters: what the experiment allows
            # (its initial state estimated alike), judged only after the fit
            fits, *_ = free_run_fit(r, truth, 'full', 1.0, 1)
            ceiling[r.name] = fits
    except IdentificationError as exc:        # a shape that excited nothing: say so
        shapes['error'] = {'message': str(exc)}
    out = {'seed': seed, 'rig': plant, 'record_s': round(record_s, 1),
           'identify_wall_s': round(ident_s, 2), 'model_evaluations': rep['model_evaluations'],
           'converged': rep['converged'], 'fit_pct': rep['fit_pct'],
           'validation_fit_pct': rep['validation_fit_pct'], 'random_shape_fit_pct': shapes,
           'random_shape_truth_fit_pct': ceiling,
           'residual_rms_rad': rep['residual_rms_rad'], 'noise_floor_rad': rep['noise_floor_rad'],
           'held': [n for n, p in rep['parameters'].items() if 'held_because' in p],
           'loosely': [n for n, p in rep['parameters'].items() if p.get('loosely')],
           'errors': judge(rep, judged)}
    if with_control:
        ident = rig / 'identified'
        out['control'] = {'ismc_nominal': control(plant, None, 'ismc')}
        if rig_path:
            # the bags' pitch zero is the bridge's (zeroed at rest), not the encoder's: the
            # loop runs on the same path, calibrated the same way
            out['control']['ismc_identified_rig_path'] = control_on_rig_path(plant, ident,
                                                                             'ismc', rig)
        else:
            out['control']['ismc_identified'] = control(plant, ident, 'ismc')
        if tune_budget:
            gains = tuned_tsmc(ident, tune_budget, rig)
            out['control']['tsmc_tuned_identified'] = control(plant, ident, 'tsmc', gains)
            out['control']['tsmc_shipped_nominal'] = control(plant, None, 'tsmc')
    return out


def summary(rigs: list) -> dict:
    def worst(key, axis_filter=None):
        vals = [v for r in rigs for f in r[key].values() for a, v in f.items()
                if isinstance(v, float) and (axis_filter is None or axis_filter(a, f))]
        return round(min(vals), 3) if vals else None
    errs = [e for r in rigs for e in r['errors'].values() if e['identifiable']]
    pct = [abs(e['error_pct']) for e in errs if 'error_pct' in e]
    inside = {}
    for r in rigs:
        for n, e in r['errors'].items():
            if e['identifiable']:
                inside.setdefault(n, []).append(e['inside_ci95'])
    out = {'rigs': len(rigs),
           'validation_fit_min_pct_one_axis_locked': worst(
               'validation_fit_pct', lambda a, f: None in f.values()),
           'validation_fit_min_pct_both_free': worst(
               'validation_fit_pct', lambda a, f: None not in f.values()),
           'random_shape_fit_min_pct': worst('random_shape_fit_pct'),
           'random_shape_truth_fit_min_pct': worst('random_shape_truth_fit_pct'),
           'random_shape_fit_below_truth_max_pp': max(
               (round(c[a] - r['random_shape_fit_pct'][n][a], 3) for r in rigs
                for n, c in r['random_shape_truth_fit_pct'].items() for a in c
                if c[a] is not None), default=None),
           'combination_error_max_pct': round(max(pct), 4) if pct else None,
           'rigs_with_every_identified_combination_within_1pct': sum(
               all(abs(e.get('error_pct', 0.0)) < 1.0 for e in r['errors'].values()
                   if e['identifiable']) for r in rigs),
           'imperfections_worst_error': {n: max(abs(r['errors'][n]['error']) for r in rigs
                                                if n in r['errors'])
                                         for n in idf.IMPERFECTIONS
                                         if any(n in r['errors'] for r in rigs)},
           'loosely_per_rig': [r['loosely'] for r in rigs],
           'inside_ci95_rigs_per_parameter': {n: sum(v) for n, v in inside.items()},
           'identify_wall_s_max': max(r['identify_wall_s'] for r in rigs)}
    if all('control' in r for r in rigs):
        for key in rigs[0]['control']:
            out[f'control_{key}_within'] = sum(r['control'][key]['within_bounds'] for r in rigs)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--rigs', type=int, default=10)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--in-process', action='store_true')
    ap.add_argument('--control', action='store_true')
    ap.add_argument('--tune-budget', type=int, default=0)
    ap.add_argument('--out', default=None)
    ap.add_argument('--rig-path', action='store_true',
                    help='record the plan through the bridge and the device emulator (realtime), '
                         'and with --control run case 4.3 that way too')
    ap.add_argument('--refit', action='store_true',
                    help='fit the bags a rig already has in --out again (no recording)')
    ap.add_argument('--segment', type=float, default=None,
                    help='the fit\'s shooting segments (s; default: trms identify\'s)')
    ap.add_argument('--reuse', action='store_true',
                    help='take the identification of a rig already in --out (its report.json)')
    ap.add_argument('--draws', type=int, default=0,
                    help='the intervals\' honesty instead: each rig under this many noise '
                         'draws, in process')
    args = ap.parse_args()
    work = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix='trms-identify-'))
    if args.draws:
        print(json.dumps([noise_draws(s, args.draws, work)
                          for s in range(args.seed, args.seed + args.rigs)], indent=1))
        return
    rigs = []
    for s in range(args.seed, args.seed + args.rigs):
        rigs.append(one_rig(s, work, not args.in_process, args.control, args.tune_budget,
                            args.reuse, args.rig_path, args.refit, args.segment))
        (work / f'rig{s}.json').write_text(json.dumps(rigs[-1], indent=1))
        print(json.dumps({'rig': s, 'errors_max_pct': max(
            (abs(e.get('error_pct', 0.0)) for e in rigs[-1]['errors'].values()), default=0.0),
            'validation': rigs[-1]['validation_fit_pct']}), file=sys.stderr)
    print(json.dumps({'summary': summary(rigs), 'rigs': rigs, 'work': str(work)}, indent=1))


if __name__ == '__main__':
    main()
