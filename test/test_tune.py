"""trms tune: the objective language, the bound penalties, and a short search whose gain file
trms sim applies."""
import math

import pytest

from trms_bringup import cli
from trms_bringup.verbs.common import ALL_BOUNDS
from trms_bringup.scenario import load_scenario, study_document
from trms_studies.tune import (PENALTY, objective, score, search_space, to_gains, to_unit,
                               tune)
from trms_common.config import ConfigError


def _item(itae=(1.0, 2.0), overshoot=(1.0, 1.0), settling=(4.0, 4.0)):
    metrics = {a: {k: 0.0 for k in ('ISE', 'IAE', 'ITSE', 'e_rms', 'e_max', 'rise_time',
                                    'steady_state_error', 'u_energy', 'u_norm', 'u_mean_abs',
                                    'chattering_tv', 'chattering_hf', 'saturation_fraction')}
               for a in ('pitch', 'yaw')}
    bounds = {}
    for i, a in enumerate(('pitch', 'yaw')):
        metrics[a].update(ITAE=itae[i], overshoot_pct=overshoot[i], settling_time=settling[i])
        bounds[a] = {'settling_time': settling[i], 'overshoot_pct': overshoot[i],
                     'steady_state_error_pct': 0.1, 'chattering_tv': 1.0, 'u_max': 2.0}
    return {'metrics': metrics, 'bounds': bounds, 'failures': []}


def test_objective_names_are_the_metrics_summed_or_per_axis_and_nothing_else():
    f = objective('ITAE + 2 * yaw_ITAE + sqrt(abs(pitch_ITAE))')
    total, value, penalty = score([_item(), _item(itae=(3.0, 4.0))], f)
    # ITAE: mean of (1+2, 3+4) = 5; yaw_ITAE mean 3; pitch_ITAE mean 2
    assert value == pytest.approx(5 + 6 + math.sqrt(2))
    assert penalty == 0.0 and total == value
    for bad in ('ITAE + __import__("os")', 'ITAE.real', 'speed', 'ITAE +'):
        with pytest.raises(ConfigError):
            objective(bad)


def test_a_run_out_of_the_bounds_is_penalised_by_its_excess():
    f = objective('ITAE')
    good = score([_item()], f)
    over = score([_item(overshoot=(10.0, 1.0))], f)          # twice the 5 % bound
    never = score([_item(settling=(math.nan, 4.0))], f)       # never settled
    assert good[2] == 0.0
    assert over[2] == pytest.approx(PENALTY * (0.1 + 1.0))
    assert never[2] == pytest.approx(PENALTY * 1.1)
    assert over[0] > good[0] and never[0] > good[0]
    # a bound left out of the constraints costs nothing (SMC's sign law and its chattering)
    free = score([_item(overshoot=(10.0, 1.0))], f, constraints=('settling_time',))
    assert free[2] == 0.0


def test_search_space_round_trips_and_stays_in_bounds():
    space = search_space('ismc')
    start = load_scenario('case41_step_disturbance').controller_config().gains['ismc']
    again = to_gains(to_unit(start, space), space, start)
    for a in ('pitch', 'yaw'):
        for g, v in start[a].items():
            assert again[a][g] == pytest.approx(v, rel=1e-12)
    corner = to_gains([1.5] * len(space), space, start)         # clipped to the bounds
    for axis, gain, low, high, log in space:
        assert corner[axis][gain] == pytest.approx(high)


def test_a_short_tune_never_ends_worse_than_its_start_and_trms_sim_applies_its_file(tmp_path):
    r = tune(study_document('case41_step_disturbance', law='sta', duration=2.0), 'sta',
             'ITAE + 0.01 * chattering_tv', budget=16, runs=2, seed=1)
    assert r['evaluations'] >= 16
    assert r['score_after'][0] <= r['score_before'][0]
    out = tmp_path / 'sta.yaml'
    assert cli.main(['tune', 'case41_step_disturbance', '--law', 'sta', '--budget', '16',
                     '--runs', '2', '--duration', '2', '--seed', '1', '--quiet',
                     '--out', str(out)]) == 0
    text = out.read_text()
    assert text.startswith('# sta gains tuned by `trms tune case41_step_disturbance')
    scn = load_scenario('case41_step_disturbance', law='sta', gains=str(out))
    gains = scn.controller_config().gains['sta']
    for a in ('pitch', 'yaw'):
        for g, v in r['best'][a].items():
            assert gains[a][g] == pytest.approx(v, rel=1e-5)      # 6 digits in the file
    with pytest.raises(ConfigError, match='no such file'):
        load_scenario('case41_step_disturbance', gains=str(tmp_path / 'missing.yaml'))


def test_the_command_lines_bound_list_is_the_one_of_trms_reproduce():
    from trms_studies.reproduce import BOUNDS
    assert ALL_BOUNDS.split(',') == list(BOUNDS)
    from trms_studies.montecarlo import bound_keys
    with pytest.raises(ConfigError, match='unknown'):
        bound_keys('settling_time,speed')


def test_montecarlo_takes_its_laws_either_way():
    ap = cli.build_parser()
    assert ap.parse_args(['montecarlo', 'x', '--law', 'smc', 'ismc']).law == ['smc', 'ismc']
    assert ap.parse_args(['montecarlo', 'x', '--law', 'smc', '--law', 'sta']).law == ['smc', 'sta']
