"""Estimators in the loop (in process): observer convergence, and control from estimates."""
import copy

import numpy as np
import pytest

from trms_analysis import metrics as M
from trms_bringup.scenario import run_scenario
from trms_engines.engine import Engine
from trms_bringup.scenario import load_scenario, scenario_from_mapping
from trms_common.config import load_yaml

_BASE = load_yaml(load_scenario('case41_step_disturbance').path)
STEP = (0.2, 0.5)
T_STEP = 0.0            # case 4.1's steps start at t = 0


def scenario(source, **plant):
    d = copy.deepcopy(_BASE)
    d['controller']['source'] = source
    d['plant'].update(plant)
    return scenario_from_mapping(d)


def setpoint_iae(r, axis):
    return M.iae(r.t, r.truth[:, 2 * axis] - STEP[axis] * (r.t >= T_STEP))


def test_observer_recovers_from_rotor_states_off_by_100_percent():
    """Closed loop (ISMC on the observer), noisy quantized encoders; at t = 8 s, hovering,
    the observer's tau1 and tau2 are set to twice their true values. Stated: within 1 s they
    are back within 5 % of the true rotor states."""
    scn = scenario('observer', noise_std=5e-4)
    eng = Engine(scn.config)
    k_wrong = 8000

    def corrupt(engine, k):
        x = list(engine.estimator.observer.x)
        x[4], x[5] = 2.0 * engine.plant.x[4], 2.0 * engine.plant.x[5]
        engine.estimator.observer.x = tuple(x)

    r = eng.run(hooks={k_wrong: corrupt})
    tau = r.truth[:, 4:6]
    est = r.estimate[:, 4:6]
    rel = np.abs(est - tau) / np.abs(tau[k_wrong])
    assert rel[k_wrong].min() >= 0.99                       # really 100 % off
    after = rel[k_wrong + 1000:k_wrong + 4000]
    assert np.all(after < 0.05), after.max(0)
    assert np.all(np.isfinite(r.truth)) and abs(r.error(0)[-1]) < 0.01


@pytest.mark.parametrize('source', ['observer', 'ured'])
def test_control_from_estimates_stays_within_1_5_times_the_true_state_iae(source):
    truth = run_scenario(scenario('truth'))
    est = run_scenario(scenario(source))
    for axis in (0, 1):
        ratio = setpoint_iae(est, axis) / setpoint_iae(truth, axis)
        assert ratio <= 1.5, (source, axis, ratio)
    # The estimate is not the truth in disguise: its rate error is visible but small.
    rate_err = np.abs(est.estimate[2000:, [1, 3]] - est.truth[2000:, [1, 3]]).max()
    assert 1e-4 < rate_err < 0.2
