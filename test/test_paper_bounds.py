"""The control bounds on the paper's cases, for the laws from the true state and from each
estimator (in process, 4096-count encoders): settling to the 2 % band in under 6 s, overshoot
under 5 %, steady-state error under 1 % of the step, |u| <= 2.5 V, chattering (total variation
of u) under 20 V/s. Case 4.1 as the control tests judge it: its step (from t = 0) before the
rotor disturbance at 5 s, and the disturbance rejected to within 2 % of the step by the end.
The judge is ``trms reproduce``'s own (``trms_studies.reproduce.bound_failures``)."""
import pytest

from trms_studies import reproduce as R
from trms_bringup.cli import main
from trms_engines.engine import run_once

CASES = {'4.1': '4.1d', '4.3': '4.3'}


def failures(case, law, source):
    c = R.case(CASES[case])
    config = R.scenario_for(c, law, source)
    t0, amps = R.step_of(config)
    return R.bound_failures(run_once(config), t0, amps,
                            R.DISTURBANCE_AT if case == '4.1' else None)


@pytest.mark.parametrize('case', sorted(CASES))
@pytest.mark.parametrize('source', ['truth', 'observer', 'ured'])
@pytest.mark.parametrize('law', ['ismc', 'tsmc'])
def test_ismc_and_tsmc_meet_the_bounds_from_the_state_and_from_each_estimator(law, source,
                                                                              case):
    assert failures(case, law, source) == []


@pytest.mark.parametrize('case', sorted(CASES))
@pytest.mark.parametrize('source', ['truth', 'observer'])
def test_sta_meets_the_bounds_from_the_state_and_from_the_observer(source, case):
    assert failures(case, 'sta', source) == []


def test_smc_tracks_but_chatters_and_the_bounds_see_it():
    """The bounds can fail: SMC's sign reaching law tracks the step and chatters far above
    20 V/s, and nothing else is out."""
    got = failures('4.3', 'smc', 'truth')
    assert got and all('chattering_tv' in f for f in got), got


def test_reproduce_short_form_writes_the_report(tmp_path, capsys):
    assert main(['reproduce', '--quick', '--quiet', '--out', str(tmp_path)]) == 0
    text = (tmp_path / 'report.md').read_text()
    assert '## Table 4' in text and '## Table 6' in text and '## Claims' in text
    # the one claim the short form can judge, held with its number; the others say so
    assert '**held**: ISMC tracks with almost zero steady-state error' in text
    assert text.count('**not run**') == 7
    assert '| 4.3 | ismc | within | - | - |' in text
    assert (tmp_path / 'case_4_3.png').stat().st_size > 10_000
