"""The batch engine equals the single engine run by run, and trms montecarlo's numbers do not
depend on how the runs were split; the worst run's YAML reproduces that run."""
import copy
import json
import math

import numpy as np
import pytest
import yaml

from trms_engines.batch import BatchEngine
from trms_engines.engine import Engine
from trms_studies.montecarlo import Spread, draws, evaluate, montecarlo, run_metrics_of
from trms_bringup.scenario import (load_scenario, scenario_from_mapping, scenario_mapping,
                                   study_document)
from trms_common.config import ConfigError, load_yaml
from trms_plant.params import Limits
from trms_interface.safety import BatchSafety, SafetyConfig, SafetySupervisor

LAWS = ('smc', 'ismc', 'tsmc', 'sta')
SOURCES = ('truth', 'observer', 'ured')


def _draws(law, source, runs=3, duration=1.2, fidelity='seed', seed=3):
    base = load_yaml(load_scenario('case41_step_disturbance').path)
    base['duration'] = duration
    base['controller'].update(law=law, source=source)
    if fidelity == 'full':
        base['plant'].update(fidelity='full', parameter_set='feedback_33_949')
        base['controller'].update(model_fidelity='full', parameter_set='feedback_33_949')
        base['estimator'] = {'model_fidelity': 'full', 'parameter_set': 'feedback_33_949'}
    # the rotor impulses inside the short run, moved per draw; a sine on an unmatched channel
    for d in base['plant']['disturbances']:
        d['t0'] = 0.6
    base['plant']['disturbances'].append({'channel': 'd2b', 'kind': 'sine', 'amplitude': 0.05,
                                          'frequency': 2.0, 't0': 0.3})
    ms = draws(base, runs, Spread(perturb=0.2, noise_std=5e-4, disturbance=0.3, shift=0.2), seed)
    return [scenario_from_mapping(m) for m in ms]


def _assert_runs_equal(scns, tol=1e-9):
    res = BatchEngine([s.config for s in scns]).run()
    for k, scn in enumerate(scns):
        one = Engine(scn.config).run()
        b = res.run(k)
        assert b.truth.shape == one.truth[:, :4].shape
        for name, got, want in (('state', b.truth, one.truth[:, :4]),
                                ('command', b.command, one.command),
                                ('applied', b.applied, one.applied)):
            err = float(np.max(np.abs(got - want)))
            assert err <= tol, f'{scn.name} run {k}: {name} differs by {err:.3g}'
    return res


@pytest.mark.parametrize('source', SOURCES)
@pytest.mark.parametrize('law', LAWS)
def test_batch_run_k_equals_the_single_engine_run_of_its_draw(law, source):
    scns = _draws(law, source)
    # the draws differ: parameters, seeds, disturbance instants
    assert len({s.seed for s in scns}) == len(scns)
    assert scns[0].plant['perturbation'] != scns[1].plant['perturbation']
    _assert_runs_equal(scns)


def test_batch_equals_single_on_the_full_model_with_coulomb_friction_and_stops():
    res = _assert_runs_equal(_draws('ismc', 'observer', fidelity='full', duration=1.0))
    assert len(res) == 3
    # a yaw stop inside the step's reach, shared by the batch: the stop's rule per element
    m = load_yaml(load_scenario('case41_step_disturbance').path)
    stopped = [scenario_from_mapping(dict(
        m, duration=1.0, name=f'stops{k}', seed=k,
        plant=dict(m['plant'], yaw_stops=[-3.0, 0.05], perturbation={'I2': 0.1 * k})))
        for k in range(2)]
    res = _assert_runs_equal(stopped)
    assert np.all(res.stop_hits > 0)            # the stops were reached, in every run


def test_batch_safety_applies_the_supervisors_rules_run_by_run():
    cfg = SafetyConfig(u_max=2.5, watchdog_timeout=0.005, latch_watchdog=False,
                       pitch_envelope=Limits(-0.5, 0.5), yaw_envelope=Limits(-1.0, 1.0))
    rng = np.random.default_rng(1)
    runs, n = 6, 400
    batch = BatchSafety(cfg, runs)
    single = [SafetySupervisor(cfg) for _ in range(runs)]
    u = rng.normal(0.0, 3.0, (n, 2, runs))
    u[rng.random((n, 2, runs)) < 0.08] = math.nan          # rejected commands
    u[:20, :, 0] = math.inf                                 # run 0: nothing valid for a while
    u[100:130, :, 1] = math.nan                            # run 1: long enough for the watchdog
    ang = rng.normal(0.0, 0.2, (n, 2, runs))
    ang[300:, 0, 2] = 0.7                                   # run 2 leaves the pitch envelope
    for k in range(n):
        t = k * 1e-3
        batch.command(t, u[k, 0], u[k, 1])
        got = batch.output(t, ang[k, 0], ang[k, 1])
        for r, s in enumerate(single):
            s.command(t, float(u[k, 0, r]), float(u[k, 1, r]))
            want = s.output(t, float(ang[k, 0, r]), float(ang[k, 1, r]))
            assert (got[0][r], got[1][r]) == want, (k, r)
    assert single[1].watchdog_trips and single[2].envelope


def test_montecarlo_numbers_do_not_depend_on_how_runs_are_split_and_the_worst_reproduces(
        tmp_path):
    kw = dict(laws=['ismc'], runs=5, spread=Spread(perturb=0.3, noise_std=1e-3), seed=11)
    base = study_document('case41_step_disturbance', duration=2.0)
    one = montecarlo(base, batch=5, workers=1, out=tmp_path, **kw)
    split = montecarlo(base, batch=2, workers=2, **kw)
    one['laws']['ismc'].pop('worst_scenario')      # the file name, written with the report
    # (NaN for a step that never settles: compared as JSON text)
    assert json.dumps(one['laws'], sort_keys=True) == json.dumps(split['laws'], sort_keys=True)
    s = one['laws']['ismc']
    assert s['runs'] == 5 and 0.0 <= s['within_bounds'] <= 1.0
    stats = s['stats']['pitch']['ITAE']
    assert stats['p5'] <= stats['p50'] <= stats['p95'] <= stats['worst']
    for f in ('report.md', 'summary.json', 'metrics_boxplot.png', 'angles_envelope.png',
              'worst_ismc.yaml'):
        assert (tmp_path / f).is_file(), f
    # the worst run's YAML, through the single engine: that run's metrics again
    worst = yaml.safe_load((tmp_path / 'worst_ismc.yaml').read_text())
    scn = scenario_from_mapping(worst)
    again = run_metrics_of(scn.config, Engine(scn.config).run())
    base = dict(load_yaml(load_scenario('case41_step_disturbance').path), duration=2.0)
    mapping = draws(base, 5, kw['spread'], 11)[s['worst_run']]
    item = evaluate([dict(mapping, controller=dict(mapping['controller'], law='ismc'))],
                    envelope=False)[0]
    for axis in ('pitch', 'yaw'):
        for key, v in item['metrics'][axis].items():
            w = again['metrics'][axis][key]
            assert (math.isnan(v) and math.isnan(w)) or abs(v - w) <= 1e-9 * max(1.0, abs(v)), \
                (axis, key, v, w)
    assert again['failures'] == item['failures']
    assert (tmp_path / 'report.md').read_text().count('| ismc |') == 1


def test_batch_refuses_what_it_cannot_run_alike():
    a, b = _draws('ismc', 'truth', runs=2)
    other = scenario_from_mapping(dict(load_yaml(load_scenario('case41_step_disturbance').path),
                                       duration=1.2, controller={'law': 'smc'}))
    with pytest.raises(ConfigError, match='controller differs'):
        BatchEngine([a.config, other.config])
    stops = scenario_from_mapping(dict(load_yaml(load_scenario('case41_step_disturbance').path),
                                       duration=1.2, plant=dict(b.plant, yaw_stops=[-1, 1])))
    with pytest.raises(ConfigError, match='the plant differs'):
        BatchEngine([a.config, stops.config])
    gust = copy.deepcopy(load_yaml(load_scenario('case41_step_disturbance').path))
    gust['plant']['disturbances'] = [{'channel': 'd2a', 'kind': 'gust', 'amplitude': 0.1,
                                      'frequency': 1.0}]
    with pytest.raises(ConfigError, match='gust'):
        BatchEngine([scenario_from_mapping(gust).config])


def test_montecarlo_on_a_dask_cluster_gets_the_local_numbers():
    distributed = pytest.importorskip('distributed')
    kw = dict(laws=['tsmc'], runs=4, spread=Spread(perturb=0.2, noise_std=5e-4), seed=2,
              batch=2)
    base = study_document('case41_step_disturbance', duration=1.5)
    here = montecarlo(base, **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        there = montecarlo(base, scheduler=cluster.scheduler_address, **kw)
        assert len(client.scheduler_info()['workers']) == 2
    assert json.dumps(here['laws'], sort_keys=True) == json.dumps(there['laws'], sort_keys=True)


def test_batch_runs_may_have_their_own_gains():
    scns = _draws('tsmc', 'observer', runs=3)
    etas = (0.2, 0.4, 0.8)
    gains = [{'tsmc': {'pitch': {'k': eta, 'boundary': 0.05 + eta / 10},
                       'yaw': {'zeta': 2 + eta}}} for eta in etas]
    scns = [scenario_from_mapping(dict(scenario_mapping(s),
                                       controller=dict(s.controller, gains=g)))
            for s, g in zip(scns, gains)]
    _assert_runs_equal(scns)
    # a sign law and a boundary layer in one batch: refused, with the reason
    mixed = [scenario_from_mapping(dict(scenario_mapping(s), controller=dict(
        s.controller, gains={'tsmc': {'pitch': {'boundary': b}}}))) for s, b in
        zip(scns[:2], (0.0, 0.1))]
    with pytest.raises(ConfigError, match='agree on whether the reaching law is continuous'):
        BatchEngine([s.config for s in mixed])


def test_killing_trms_montecarlo_ends_its_worker_processes(tmp_path, run_processes,
                                                           left_behind):
    import subprocess
    import sys
    import time
    out = tmp_path / 'mc'
    cmd = [sys.executable, '-m', 'trms_bringup.cli', 'montecarlo', 'case41_step_disturbance',
           '--runs', '400', '--batch', '20', '--workers', '2', '--quiet', '--out', str(out)]
    parent = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        end = time.monotonic() + 60
        while len(run_processes(str(out))) < 3:        # the command and its two workers
            assert parent.poll() is None, 'trms montecarlo ended before it was killed'
            assert time.monotonic() < end, 'the workers did not start'
            time.sleep(0.2)
    finally:
        parent.kill()
        parent.wait()
    left = left_behind(str(out), within=3.0)
    assert not left, left


def test_a_rig_s_imperfect_actuator_compensated_runs_alike_in_a_batch():
    """Dead zones, offsets and a delay in the plant, the controller compensating and the
    observer modelling the actuator (rig.yaml's loop): run k of a batch is its single run."""
    act = {'dead_zone': [0.12, 0.08], 'voltage_offset': [0.03, -0.02]}
    scns = _draws('ismc', 'observer', runs=2, fidelity='full')
    for s in scns:
        s.plant.update(act, input_delay=1)
        s.controller.update(act)
        s.estimator.update(act)
    _assert_runs_equal([scenario_from_mapping(scenario_mapping(s)) for s in scns])
