"""trms identify end to end: the plan's scenarios, an experiment recorded through the ROS
graph, the fit from its bag alone, and the refusals of bad input."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from trms_bringup.cli import main
from trms_analysis.identification import IMPERFECTIONS
from trms_analysis.idrecords import record_of_plant
from trms_plant.model import TrmsPlant
from trms_plant.params import PARAMETER_NAMES, PlantConfig
from trms_studies.identify import _noise_floor, free_run_fit
from trms_studies.identify_plan import PLAN, write_plan
from trms_studies.identify_report import envelope
from trms_bringup.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def test_the_plan_writes_loadable_experiments_within_180_s_of_rig_time(tmp_path):
    paths = write_plan(tmp_path)
    assert [p.stem for p in paths] == [p[0] for p in PLAN]
    total = 0.0
    for p in paths:
        scn = load_scenario(str(p))
        assert not scn.closed_loop and scn.excitation
        total += scn.duration
    assert total <= 180.0
    assert 'trms identify runs/id_pitch/bag' in (tmp_path / 'plan.md').read_text()


def test_a_figure_s_line_keeps_every_extreme_of_a_long_record():
    """The figures draw a long record from its envelope: far fewer points, in time order,
    with each run's highest and lowest (a one-sample spike too) and the same range."""
    import numpy as np
    t = np.arange(180_001) * 1e-3
    y = np.sin(2 * np.pi * 0.3 * t) + 1e-3 * np.random.default_rng(1).standard_normal(t.size)
    y[123_457] = 3.0
    tt, yy = envelope(t, y)
    assert len(tt) <= 3001 and np.all(np.diff(tt) > 0)
    assert yy.max() == 3.0 and yy.min() == y.min() and tt[-1] == t[-1]
    # every bucket's extremes are there: the drawn line leaves no sample's value outside
    size = t.size // 1500
    for b in (0, 700, 1499):
        seg = y[b * size:(b + 1) * size]
        inside = yy[(tt >= t[b * size]) & (tt < t[b * size] + size * 1e-3 - 1e-9)]
        assert inside.max() == seg.max() and inside.min() == seg.min()
    short = np.arange(10.0)
    assert envelope(short, short)[1] is short


def test_a_free_run_of_the_rig_s_own_model_on_yaw_is_judged_at_the_noise():
    """Nothing restores the yaw, so a free run carries any error of its initial rate to the
    record's end: estimated from the first seconds alone, the rig's own parameters fitted
    this PRBS on yaw at 99.56 % where the noise allows 99.78 %; from the whole record, at
    it."""
    plant = TrmsPlant(PlantConfig.from_mapping(dict(
        parameter_set='feedback_33_949', fidelity='full', locked='pitch', noise_std=5e-4,
        counts_per_turn=4096)), np.random.default_rng(2))
    n = 20000
    t = np.arange(n) * 1e-3
    levels = np.random.default_rng(2).choice([-0.8, 0.8], size=40)
    u2 = np.where(t < 1, 0.0, levels[(t // 0.5).astype(int)] + 0.4 * np.sin(1.3 * t))
    rec, _ = record_of_plant('yaw', plant, np.column_stack([np.zeros(n), u2]))
    truth = {p: getattr(plant.params, p) for p in PARAMETER_NAMES}
    truth.update({k: 0.0 for k in IMPERFECTIONS})
    fits, y_, _, _ = free_run_fit(rec, truth, 'full', 1.0, 1)
    at_noise = 100.0 * (1.0 - _noise_floor(rec) / np.std(y_[:, 1]))
    assert fits['yaw'] > at_noise - 0.05


def test_the_newton_step_in_the_delay_points_from_a_period_off_to_the_rig_s_delay():
    """With more than a minute of data the whole delay is walked on a third of the segments,
    where a period moves the cost by a few units of chi-square. A fit whose whole delay is a
    period off leaves the delay's undamped Gauss-Newton step (the delay freed at the
    estimate) pointing at the rig's delay by more than the threshold at which trms identify
    walks the delay again on all the data; at the rig's own delay, less."""
    from trms_analysis import identification as idf
    from trms_analysis.idfit import covariance_at, fit
    from trms_studies.identify import DELAY_RECHECK
    plant = TrmsPlant(PlantConfig.from_mapping(dict(
        parameter_set='feedback_33_949', fidelity='seed', locked='yaw', noise_std=5e-4,
        perturbation={'b1': -0.12, 'T10': -0.1}, input_delay=2)), np.random.default_rng(3))
    t = np.arange(40000) * 1e-3
    u1 = np.where(t < 1, 0.0, np.select([t % 12 < 4, t % 12 < 7, t % 12 < 9], [0.8, 1.4, -0.9],
                                        0.4) + 0.3 * np.sin(2.1 * t) + 0.2 * np.sin(5.3 * t))
    rec, _ = record_of_plant('pitch', plant, np.column_stack([u1, np.zeros_like(u1)]))
    shots = [idf.Shooting.of(rec, 1.0, 2)]
    yaw = ('I2', 'a2', 'b2', 'B1phi', 'B2phi', 'K2', 'T20', 'T21', 'Kc', 'Tp', 'T0', 'Kgy', 'H',
           'dead_zone_tail', 'voltage_offset_tail', 'input_delay')
    step = {}
    for whole in (1, 2, 3):
        unk = idf.unknowns(plant.params, [rec], 'seed', fix=yaw)
        unk.start['input_delay'] = float(whole)
        res = fit(shots, unk, 'seed')
        free = idf.Unknowns(dict(res.values), list(res.unknowns.free) + ['input_delay'],
                            unk.scale)
        step[whole] = covariance_at(shots, free, 'seed', res.locals).newton['input_delay']
    assert step[1] > DELAY_RECHECK and step[3] < -DELAY_RECHECK, step
    assert abs(step[2]) < DELAY_RECHECK, step


def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / 'out'
    assert main(['identify', str(tmp_path / 'nothing'), '--out', str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('trms identify: error:')
    assert not out.exists()
    assert main(['identify', '--out', str(out)]) == 2
    assert main(['identify', str(tmp_path), '--fix', 'nonsense', '--out', str(out)]) == 1
    assert 'unknown parameter' in capsys.readouterr().err
    assert not out.exists()


def test_an_experiment_recorded_through_the_graph_identifies_its_rig(tmp_path):
    """The plan's pitch experiment, shortened to its first negative steps, on a rig off the
    Feedback set with a dead zone and an encoder offset, recorded by `trms run`; `trms
    identify` on the bag alone."""
    write_plan(tmp_path / 'plan', plant={'perturbation': {'b1': -0.1, 'Mg': 0.08},
                                         'dead_zone': [0.1, 0.0],
                                         'encoder_offset': [0.02, 0.0]})
    env = dict(os.environ, ROS_DOMAIN_ID='77')
    trms = [sys.executable, '-m', 'trms_bringup.cli']
    run = subprocess.run(trms + ['run', str(tmp_path / 'plan' / 'id_pitch.yaml'), '--duration',
                                 '27', '--out', str(tmp_path / 'run'), '--quiet'],
                         capture_output=True, text=True, timeout=180, env=env, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-2000:]
    fix = ['I2', 'a2', 'b2', 'B1phi', 'B2phi', 'K2', 'T20', 'T21', 'Kc', 'Tp', 'T0', 'Kgy', 'H',
           'dead_zone_tail', 'voltage_offset_tail', 'input_delay', 'B2psi']
    ident = subprocess.run(trms + ['identify', str(tmp_path / 'run' / 'bag'), '--fidelity',
                                   'full', '--fix', *fix, '--out', str(tmp_path / 'id'),
                                   '--quiet'],
                           capture_output=True, text=True, timeout=300, env=env)
    assert ident.returncode == 0, ident.stderr[-2000:]
    rep = json.loads((tmp_path / 'id' / 'report.json').read_text())
    assert rep['fit_pct']['run']['pitch'] > 97.0
    assert abs(rep['parameters']['dead_zone_main']['estimate'] - 0.1) < 0.01
    assert abs(rep['parameters']['encoder_offset_pitch']['estimate'] - 0.02) < 0.002
    mg = rep['parameters']['Mg']
    assert mg['combination'] == 'Mg / I1'
    assert abs(mg['estimate'] / (0.32 * 1.08) - 1) < 0.01
    params = yaml.safe_load((tmp_path / 'id' / 'params.yaml').read_text())
    scn = load_scenario(str(tmp_path / 'plan' / 'val_pitch.yaml'))
    assert params['name'].startswith('identified')
    rig = yaml.safe_load((tmp_path / 'id' / 'rig.yaml').read_text())['plant']
    assert rig['parameter_set'].endswith('params.yaml') and scn.plant['locked'] == 'yaw'
    assert (tmp_path / 'id' / 'fit_run.png').is_file()
    assert 'Mg / I1' in (tmp_path / 'id' / 'report.md').read_text()
    # a fit cut short says so, keeps its report marked as such, and exits 1
    short = subprocess.run(trms + ['identify', str(tmp_path / 'run' / 'bag'), '--fix', *fix,
                                   '--max-iter', '1', '--out', str(tmp_path / 'short'),
                                   '--quiet'], capture_output=True, text=True, timeout=300,
                           env=env)
    assert short.returncode == 1 and 'did not converge' in short.stderr
    assert json.loads((tmp_path / 'short' / 'report.json').read_text())['converged'] is False
    assert 'did not converge' in (tmp_path / 'short' / 'report.md').read_text()


def test_a_monte_carlo_around_an_identification_draws_within_its_intervals(tmp_path):
    from trms_studies.montecarlo import Spread, bounds_around, draws
    rep = {'parameters': {
        'b1': {'identifiable': True, 'estimate': 0.1, 'ci95': [0.099, 0.101]},
        'I1': {'identifiable': False, 'estimate': 0.068, 'ci95': None,
               'held_because': 'not separable from the angles (pitch inertia ...)'},
        'H': {'identifiable': False, 'estimate': 0.03, 'ci95': None,
              'held_because': 'poorly determined by these data'}}}
    (tmp_path / 'report.json').write_text(json.dumps(rep))
    around = bounds_around(tmp_path / 'report.json')
    assert dict(around) == {'b1': pytest.approx(0.01), 'I1': 0.0}
    base = {'name': 'x', 'plant': {'parameter_set': 'feedback_33_949'}}
    got = draws(base, 50, Spread(perturb=0.2, around=around), seed=1)
    r = {n: [d['plant']['perturbation'][n] for d in got] for n in ('b1', 'I1', 'H')}
    assert max(map(abs, r['b1'])) <= 0.01 + 1e-12 and set(r['I1']) == {0.0}
    assert max(map(abs, r['H'])) > 0.05


def test_the_rig_workflow_on_the_emulated_rig(tmp_path):
    """The workflow's short version through the rig path: an open-loop experiment on the
    bridge and the device emulator (realtime), identified from its bag, then trms tune on a
    scenario whose plant is the identified rig, trms montecarlo around it, and trms sim."""
    rig = load_scenario('rig_emulated_step')
    exp = {'name': 'rig_pitch', 'duration': 12.0, 'rate_hz': 1000, 'seed': 0,
           'plant': {'parameter_set': 'feedback_33_949', 'fidelity': 'full', 'locked': 'yaw',
                     'counts_per_turn': 4096, 'noise_std': 0.0005,
                     'perturbation': {'Mg': 0.1}},
           'safety': {'watchdog_timeout': 0.1},
           'open_loop': {'main': [{'kind': 'steps', 't0': 1.0, 'dwell': 2.5,
                                   'levels': [0.6, 1.1, -0.7, -1.1]},
                                  {'kind': 'multisine', 't0': 1.0, 't1': 11.0,
                                   'amplitude': 0.3, 'f_min': 0.2, 'f_max': 1.5}]},
           'bridge': rig.bridge}
    (tmp_path / 'rig_pitch.yaml').write_text(yaml.safe_dump(exp))
    env = dict(os.environ, ROS_DOMAIN_ID='78')
    trms = [sys.executable, '-m', 'trms_bringup.cli']

    def run(*args, timeout=240):
        p = subprocess.run(trms + [str(a) for a in args], capture_output=True, text=True,
                           timeout=timeout, env=env, cwd=tmp_path)
        assert p.returncode == 0, (args, p.stderr[-2000:])
        return p
    run('run', tmp_path / 'rig_pitch.yaml', '--out', tmp_path / 'rec', '--quiet')
    yaw = ['I2', 'a2', 'b2', 'B1phi', 'B2phi', 'K2', 'T20', 'T21', 'Kc', 'Tp', 'T0', 'Kgy', 'H',
           'dead_zone_tail', 'voltage_offset_tail']
    run('identify', tmp_path / 'rec' / 'bag', '--fix', *yaw, '--out', tmp_path / 'id', '--quiet')
    rep = json.loads((tmp_path / 'id' / 'report.json').read_text())
    assert rep['fit_pct']['rec']['pitch'] > 95.0
    mg = rep['parameters']['Mg']
    assert mg['combination'] == 'Mg / I1' and abs(mg['estimate'] / (0.32 * 1.1) - 1) < 0.02
    found = yaml.safe_load((tmp_path / 'id' / 'rig.yaml').read_text())
    # the loop as rig.yaml closes it: its model in the controller and the observer
    assert found['controller']['parameter_set'] == found['plant']['parameter_set'] == \
        found['estimator']['parameter_set'] == str((tmp_path / 'id' / 'params.yaml').resolve())
    scn = yaml.safe_load((ROOT / 'config' / 'scenarios' / 'case43_step.yaml').read_text())
    scn.update(plant=dict(found['plant'], counts_per_turn=4096),
               controller=dict(scn['controller'], **found['controller']),
               estimator=found['estimator'])
    (tmp_path / 'on_rig.yaml').write_text(yaml.safe_dump(scn))
    run('tune', tmp_path / 'on_rig.yaml', '--law', 'ismc', '--budget', 6, '--runs', 2,
        '--duration', 3, '--out', tmp_path / 'ismc.yaml', '--quiet')
    run('montecarlo', tmp_path / 'on_rig.yaml', '--runs', 4, '--duration', 3, '--around',
        tmp_path / 'id' / 'report.json', '--gains', tmp_path / 'ismc.yaml', '--out',
        tmp_path / 'mc', '--quiet')
    mc = json.loads((tmp_path / 'mc' / 'summary.json').read_text())
    assert mc['runs'] == 4 and dict(map(tuple, mc['spread']['around']))['Mg'] < 0.05
    run('sim', tmp_path / 'on_rig.yaml', '--gains', tmp_path / 'ismc.yaml', '--duration', 3,
        '--out', tmp_path / 'sim', '--quiet')
    assert (tmp_path / 'sim' / 'metrics.json').is_file()


def test_records_sampled_at_different_rates_are_refused_in_one_line(tmp_path):
    """Two records 1 ms and 2 ms apart are refused before any fit, nothing written; a few
    ppm between two bags' stamps (a rig path's) is one rate."""
    import numpy as np
    from trms_analysis.idrecords import IdentificationError, make_record
    from trms_studies.identify import RATE_TOLERANCE, identify_records

    def record(period_ns):
        n = 3000
        k = np.arange(n)
        y = np.column_stack([0.1 * np.sin(k * 1e-3), np.zeros(n)])
        return make_record(f'r{period_ns}', (k * period_ns).astype(np.int64), y,
                           np.zeros((n, 2)))
    with pytest.raises(IdentificationError, match='different rates'):
        identify_records([record(1_000_000)], tmp_path / 'out', validate=[record(2_000_000)])
    assert not (tmp_path / 'out').exists()
    assert 1_000_005 / 1_000_000 - 1 < RATE_TOLERANCE
