"""The laws on a rig that is not the paper's model (config/scenarios/rig_model_*.yaml): the
full-fidelity Feedback 33-949 plant, the controller on the full nominal model or on the paper's
seed model, with the gains each scenario carries. In process, from the true state; the step is
judged before the matched disturbance at 9 s, and the steady-state error over the last second,
after it has been rejected."""
import pytest

from trms_bringup.scenario import run_scenario
from trms_studies.reproduce import bound_checks, step_of
from trms_bringup.scenario import load_scenario

DISTURBANCE_AT = 9.0
CASES = [  # scenario, law, settling (s), overshoot (%)
    ('rig_model_full', 'ismc', 6.0, 5.0),
    ('rig_model_full', 'tsmc', 6.0, 5.0),
    ('rig_model_full', 'smc', 6.0, 5.0),
    ('rig_model_seed', 'ismc', 10.0, 10.0),
    ('rig_model_seed', 'tsmc', 10.0, 10.0),
]


@pytest.mark.parametrize('name, law, settling, overshoot', CASES)
def test_the_law_meets_the_bounds_on_a_rig_that_is_not_the_model(name, law, settling, overshoot):
    scn = load_scenario(name, law=law)
    assert scn.plant['fidelity'] == 'full' and scn.plant['parameter_set'] == 'feedback_33_949'
    t0, amps = step_of(scn.config)
    checks = bound_checks(run_scenario(scn), t0, amps, DISTURBANCE_AT)
    for axis, c in checks.items():
        assert c['settling_time'] < settling, (axis, c)         # NaN (never) fails too
        assert c['overshoot_pct'] < overshoot, (axis, c)
        assert c['steady_state_error_pct'] < 1.0, (axis, c)
        assert c['u_max'] <= 2.5, (axis, c)
