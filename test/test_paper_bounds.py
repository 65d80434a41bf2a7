"""The control bounds on the paper's cases, for the laws from the true state and from each
estimator (in process, 4096-count encoders): settling to the 2 % band in under 6 s, overshoot
under 5 %, steady-state error under 1 % of the step, |u| <= 2.5 V, chattering (total variation
of u) under 20 V/s. Case 4.1 as the control tests judge it: its step (from t = 0) before the
rotor disturbance at 5 s, and the disturbance rejected to within 2 % of the step by the end."""
import copy

import numpy as np
import pytest

from trms_analysis import metrics as M
from trms_bringup.engine import run_scenario
from trms_bringup.scenario import load_scenario, scenario_from_mapping
from trms_common.config import load_yaml

CASES = {'4.1': ('case41_step_disturbance', 0.0), '4.3': ('case43_step', 1.0)}
STEP = (0.2, 0.5)
DISTURBANCE_AT = 5.0            # case 4.1's rotor impulses


def run(case, law, source):
    name, _ = CASES[case]
    d = copy.deepcopy(load_yaml(load_scenario(name).path))
    d['controller'].update(law=law, source=source)
    return run_scenario(scenario_from_mapping(d))


def bound_failures(case, r) -> list:
    """What is out of bounds, in words (empty: within every bound)."""
    t_step = CASES[case][1]
    window = r.t < DISTURBANCE_AT if case == '4.1' else np.ones(r.t.size, bool)
    tail = r.t >= r.t[-1] - 1.0
    out = []
    for axis, name in enumerate(('pitch', 'yaw')):
        y, amp, u = r.truth[:, 2 * axis], STEP[axis], r.command[:, axis]
        m = M.step_metrics(r.t[window], y[window], t_step, 0.0, amp)
        checks = {
            'settling_time': (m['settling_time'], 6.0),
            'overshoot_pct': (m['overshoot_pct'], 5.0),
            'steady_state_error_pct': (100 * np.mean(np.abs(y[tail] - amp)) / amp, 1.0),
            'chattering_tv': (M.chattering_tv(r.t, u), 20.0),
        }
        if case == '4.1':
            checks['end_error_pct'] = (100 * np.max(np.abs(y[tail] - amp)) / amp, 2.0)
        for key, (value, limit) in checks.items():
            if not value < limit:                   # NaN (never settled) fails too
                out.append(f'{name} {key} {value:.3g} (bound {limit:g})')
        if np.max(np.abs(u)) > 2.5:
            out.append(f'{name} |u| {np.max(np.abs(u)):.3g} V')
    return out


@pytest.mark.parametrize('case', sorted(CASES))
@pytest.mark.parametrize('source', ['truth', 'observer', 'ured'])
@pytest.mark.parametrize('law', ['ismc', 'tsmc'])
def test_ismc_and_tsmc_meet_the_bounds_from_the_state_and_from_each_estimator(law, source,
                                                                              case):
    assert bound_failures(case, run(case, law, source)) == []


@pytest.mark.parametrize('case', sorted(CASES))
@pytest.mark.parametrize('source', ['truth', 'observer'])
def test_sta_meets_the_bounds_from_the_state_and_from_the_observer(source, case):
    assert bound_failures(case, run(case, 'sta', source)) == []


def test_smc_tracks_but_chatters_and_the_bounds_see_it():
    """The bounds can fail: SMC's sign reaching law tracks the step and chatters far above
    20 V/s, and nothing else is out."""
    failures = bound_failures('4.3', run('4.3', 'smc', 'truth'))
    assert failures and all('chattering_tv' in f for f in failures), failures
