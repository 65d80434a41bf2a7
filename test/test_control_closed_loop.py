"""Closed-loop behaviour of the laws, in process on the plant core with the true state."""
import copy

import numpy as np
import pytest

from trms_analysis import metrics as M
from trms_bringup.scenario import run_scenario
from trms_engines.engine import Engine
from trms_bringup.scenario import load_scenario, scenario_from_mapping
from trms_common.config import load_yaml

STEP = {'pitch': 0.2, 'yaw': 0.5}
T_STEP = 1.0
_BASE = load_yaml(load_scenario('case43_step').path)


def step_scenario(law, *, fidelity='seed', disturbances=None, duration=None):
    d = copy.deepcopy(_BASE)
    d['plant']['fidelity'] = fidelity
    d['controller'].update(law=law, model_fidelity=fidelity)
    if disturbances:
        d['plant']['disturbances'] = disturbances
    if duration:
        d['duration'] = duration
    return scenario_from_mapping(d)


_CACHE = {}


def run(law, **kw):
    key = (law, tuple(sorted((k, repr(v)) for k, v in kw.items())))
    if key not in _CACHE:
        _CACHE[key] = run_scenario(step_scenario(law, **kw))
    return _CACHE[key]


def setpoint_iae(r, axis):
    """IAE against the commanded step (the prefiltered y_d is tracked almost exactly)."""
    amp = STEP[('pitch', 'yaw')[axis]]
    return M.iae(r.t, r.truth[:, 2 * axis] - amp * (r.t >= T_STEP))


@pytest.mark.parametrize('law', ['smc', 'ismc', 'tsmc'])
def test_step_settles_within_6s_without_overshoot_and_within_the_voltage_limit(law):
    r = run(law)
    for axis, name in enumerate(('pitch', 'yaw')):
        m = M.step_metrics(r.t, r.truth[:, 2 * axis], T_STEP, 0.0, STEP[name])
        assert m['settling_time'] <= 6.0, (name, m)
        assert m['overshoot_pct'] < 5.0, (name, m)
    assert np.max(np.abs(r.command)) <= 2.5
    assert np.max(np.abs(r.applied)) <= 2.5


def test_ismc_removes_a_constant_matched_disturbance():
    dist = [{'channel': 'd3a', 'kind': 'step', 'amplitude': 0.2, 't0': 2.0},
            {'channel': 'd3b', 'kind': 'step', 'amplitude': -0.2, 't0': 2.0}]
    r = run('ismc', disturbances=dist, duration=14.0)
    for axis in (0, 1):
        assert M.steady_state_error(r.t, r.error(axis), tail=2.0) < 1e-3
    # The disturbance is real: SMC's linear surface, with no integral, keeps an offset.
    s = run('smc', disturbances=dist, duration=14.0)
    i_err = max(M.steady_state_error(r.t, r.error(a), tail=2.0) for a in (0, 1))
    s_err = max(M.steady_state_error(s.t, s.error(a), tail=2.0) for a in (0, 1))
    assert s_err > 3 * i_err


@pytest.mark.parametrize('law', ['ismc', 'tsmc'])
def test_chattering_at_least_five_times_lower_than_smc(law):
    smc, other = run('smc'), run(law)
    for axis in (0, 1):
        tv_smc = M.chattering_tv(smc.t, smc.command[:, axis])
        tv = M.chattering_tv(other.t, other.command[:, axis])
        assert tv * 5 <= tv_smc, (axis, tv, tv_smc)


@pytest.mark.parametrize('law', ['smc', 'ismc', 'tsmc'])
def test_full_fidelity_plant_stays_stable_within_twice_the_seed_iae(law):
    seed, full = run(law), run(law, fidelity='full')
    assert np.all(np.isfinite(full.truth))
    for axis in (0, 1):
        ratio = setpoint_iae(full, axis) / setpoint_iae(seed, axis)
        assert ratio <= 2.0, (axis, ratio)
        # Stable: at rest at the end, near the target. Without an integral (smc, tsmc) Coulomb
        # friction leaves an offset of about B2/(I c1) (0.12 rad in yaw), which is bounded.
        amp = STEP[('pitch', 'yaw')[axis]]
        assert abs(full.error(axis)[-1]) < 0.3 * amp
        assert np.max(np.abs(full.truth[-2000:, 2 * axis + 1])) < 0.02


def test_switching_between_ismc_and_tsmc_is_bumpless():
    scn = step_scenario('ismc', disturbances=[
        {'channel': 'd3a', 'kind': 'step', 'amplitude': 0.1, 't0': 1.5}])
    eng = Engine(scn.config)
    switches = {2500: 'tsmc', 5000: 'ismc', 7500: 'tsmc'}

    def hook(law):
        return lambda engine, k: engine.controller.switch(law, engine.plant.x,
                                                          engine.reference_at(k))

    r = eng.run(hooks={k: hook(law) for k, law in switches.items()})
    assert [law for _, law in r.law] == ['ismc', 'tsmc', 'ismc', 'tsmc']
    steps = np.abs(np.diff(r.command, axis=0))
    typical = np.median(steps)
    for k in switches:
        jump = np.max(np.abs(r.command[k] - r.command[k - 1]))
        assert jump < 0.1, (k, jump)
        assert jump < 10 * typical + 1e-3
    for axis, name in enumerate(('pitch', 'yaw')):
        m = M.step_metrics(r.t, r.truth[:, 2 * axis], T_STEP, 0.0, STEP[name])
        assert m['settling_time'] <= 6.0


def test_an_abrupt_switch_would_bump():
    """The bumpless mechanism is what keeps the jump small: without it, the jump is large."""
    scn = step_scenario('ismc', disturbances=[
        {'channel': 'd3a', 'kind': 'step', 'amplitude': 0.3, 't0': 1.5}])
    eng = Engine(scn.config)
    from trms_control.laws import make_axis

    def abrupt(engine, k):
        c = engine.controller
        # fresh super-twisting axes, their integrator at 0: no bumpless start
        c.axes = [make_axis('sta', c.config.gains['sta'][a], a) for a in ('pitch', 'yaw')]
        c.law = 'sta'

    r = eng.run(steps=4000, hooks={3000: abrupt})
    assert np.max(np.abs(r.command[3000] - r.command[2999])) > 0.1


@pytest.mark.parametrize('law', ['smc', 'tsmc', 'sta'])
def test_the_integral_variant_removes_the_offset_a_model_mismatch_leaves(law):
    """On a plant whose gravity moment is 5 % off the controller's model, the paper's surface
    settles where s = 0 with e = -y''_model / c1 (docs/control.md section 9); the integral term
    c0 takes the offset away. c0 = 0 is the paper's form, bit for bit."""
    import copy

    import numpy as np

    from trms_bringup.scenario import run_scenario
    from trms_bringup.scenario import load_scenario, scenario_from_mapping, scenario_mapping

    base = scenario_mapping(load_scenario('case43_step', law=law, duration=10.0))
    base['plant']['perturbation'] = {'Mg': -0.05}

    def pitch_offset(c0):
        d = copy.deepcopy(base)
        if c0 is not None:
            d['controller']['gains'] = {law: {'pitch': {'c0': c0}, 'yaw': {'c0': c0}}}
        r = run_scenario(scenario_from_mapping(d))
        tail = r.t >= r.t[-1] - 1.0
        return float(np.mean(np.abs(r.truth[tail, 0] - 0.2))), r

    paper, r_paper = pitch_offset(None)
    zero, r_zero = pitch_offset(0.0)
    assert np.array_equal(r_paper.command, r_zero.command)     # c0 = 0: the paper's form
    with_integral, _ = pitch_offset(3.0)
    assert paper > 0.05 * 0.2, paper                           # the offset: over 5 % of the step
    assert with_integral < 0.2 * paper, (paper, with_integral)


@pytest.mark.parametrize('fault', [
    {'kind': 'encoder_glitch', 't0': 2.0, 'axis': 'yaw', 'counts': 400},
    {'kind': 'encoder_stuck', 't0': 2.0, 'duration': 0.0, 'axis': 'pitch'}])
def test_an_encoder_fault_on_the_simulated_plant_faults_to_zero_volts_not_a_chase(fault):
    """A glitch (400 counts for one sample: some 600 rad/s) or a stuck encoder in closed loop,
    during the step: the supervisor's plausibility check latches and the rotors get 0 V from
    then on, instead of the controller chasing a reading the beam never had. (A stuck reading
    is told from a beam at rest only while the controller holds its rotor at the limit for
    ``stuck_timeout``: here, with a 1.2 V clamp, the main rotor chasing the frozen pitch.)"""
    d = copy.deepcopy(_BASE)
    d['faults'] = [fault]
    d['duration'] = 3.0
    if fault['kind'] == 'encoder_stuck':
        d['plant']['u_max'], d['duration'] = 1.2, 6.0
    engine = Engine(scenario_from_mapping(d).config)
    r = engine.run()
    k0 = int(round(fault['t0'] * 1000))
    assert np.abs(r.applied[k0 - 200:k0]).max() > 0.1        # driven up to the fault
    cut = np.flatnonzero(np.any(r.applied != 0.0, axis=1))[-1] + 1
    assert cut < r.t.size - 100                              # and 0 V for good after it
    # the glitch in the period it is read; the stuck encoder once the rotor has been at its
    # limit for stuck_timeout (1 s) with the reading still
    assert r.t[cut] - fault['t0'] < (0.0015 if fault['kind'] == 'encoder_glitch' else 2.5)
    assert engine.safety.implausible and engine.safety.implausible_trips == 1
    assert engine.safety.implausible_why.startswith(fault['axis'])
