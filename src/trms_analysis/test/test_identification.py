"""Identification: the model's symmetries, the fit on short synthetic records with a known
truth, and the one-line refusals of data that cannot be identified from."""
import numpy as np
import pytest

from trms_analysis import identification as idf
from trms_analysis.idfit import fit
from trms_analysis.idrecords import IdentificationError, make_record, record_of_plant
from trms_analysis.idsignal import cubic_residuals, first_order
from trms_plant.model import TrmsPlant
from trms_plant.params import PARAMETER_NAMES, PlantConfig, load_parameter_set

YAW_PARAMETERS = ('I2', 'a2', 'b2', 'B1phi', 'B2phi', 'K2', 'T20', 'T21', 'Kc', 'Tp', 'T0',
                  'Kgy', 'H', 'dead_zone_tail', 'voltage_offset_tail')


def pitch_record(seconds=12.0, fidelity='seed', **plant):
    """A yaw-locked pitch experiment on a plant off the Feedback set, with imperfections:
    (record, the true values of every unknown)."""
    spec = dict(parameter_set='feedback_33_949', fidelity=fidelity, locked='yaw',
                noise_std=5e-4, perturbation={'I1': 0.1, 'b1': -0.12, 'Mg': 0.07, 'T10': -0.1},
                dead_zone=[0.12, 0.0], voltage_offset=[0.03, 0.0], encoder_offset=[0.02, 0.0])
    spec.update(plant)
    plant_ = TrmsPlant(PlantConfig.from_mapping(spec), np.random.default_rng(3))
    n = int(seconds * 1000)
    t = np.arange(n) * 1e-3
    u1 = np.where(t < 1, 0.0, np.select([t < 4, t < 7, t < 9], [0.8, 1.4, -0.9], 0.4))
    u1 = u1 + np.where(t > 1, 0.3 * np.sin(2.1 * t) + 0.2 * np.sin(5.3 * t), 0.0)
    rec, _ = record_of_plant('pitch', plant_, np.column_stack([u1, np.zeros(n)]))
    truth = {p: getattr(plant_.params, p) for p in PARAMETER_NAMES}
    truth.update(dead_zone_main=0.12, dead_zone_tail=0.0, voltage_offset_main=0.03,
                 voltage_offset_tail=0.0, encoder_offset_pitch=0.02, input_delay=0.0)
    return rec, truth


@pytest.fixture(scope='module')
def pitch_fit():
    rec, truth = pitch_record()
    start = load_parameter_set('feedback_33_949')
    unk = idf.unknowns(start, [rec], 'seed', fix=YAW_PARAMETERS)
    res = fit([idf.Shooting.of(rec, 1.0, 2)], unk, 'seed')
    return rec, truth, res


@pytest.mark.parametrize('fidelity', ['seed', 'full'])
def test_a_symmetry_leaves_the_angles_as_they_were_and_a_change_off_it_does_not(fidelity):
    rec, truth = pitch_record(4.0, fidelity)
    rec.locked = 'none'             # both equations evaluated: every symmetry's terms
    rec.y = rec.y + np.column_stack([np.zeros(len(rec.y)), 0.2 * np.sin(rec.t)])
    sh = idf.Shooting.of(rec, 1.0, 2)
    truth.update({'tau1_0@0': 0.3, 'tau2_0@0': 0.2, 'MR_0@0': 0.01})
    locs = [np.tile([0.1, 0.2, 0.3, 0.4], (len(sh.starts), 1))]
    base = idf.simulate_segments([sh], [truth], [locs], fidelity, 1e-3)[0]
    for name, sym in idf.symmetries(fidelity).items():
        # each unknown times 1.3 ** its exponent (a record's rotor start by its name)
        scaled = {n: v * 1.3 ** sym.get(n.split('@')[0], 0) for n, v in truth.items()}
        got = idf.simulate_segments([sh], [scaled], [locs], fidelity, 1e-3)[0]
        assert np.abs(got - base).max() < 1e-9, name
    off = dict(truth, b1=truth['b1'] * 1.3)
    got = idf.simulate_segments([sh], [off], [locs], fidelity, 1e-3)[0]
    assert np.abs(got - base).max() > 1e-3


def test_the_fit_recovers_the_identifiable_combinations_and_the_imperfections(pitch_fit):
    rec, truth, res = pitch_fit
    assert res.converged
    assert res.sigma < 1e-3                         # the noise floor (0.5 mrad + quantization)
    held = [g for g in idf.GAUGE if g in res.held or g in YAW_PARAMETERS]
    combos = idf.combinations([n for n in res.unknowns.free if '@' not in n], held, 'seed')
    std = res.std()
    for n, combo in combos.items():
        if n == 'input_delay':          # periods; little of it in 12 s of one axis
            assert abs(res.values[n] - truth[n]) < max(0.5, 4 * std[n]), (res.values[n], std[n])
            continue
        if n in idf.IMPERFECTIONS:
            assert abs(res.values[n] - truth[n]) < 0.01, n      # V, rad
            continue
        est = idf.combination_value(combo, res.values)
        true = idf.combination_value(combo, truth)
        # within 1 %, or within four of its own standard deviations where the data say
        # less (the pitch's damping, from 12 s of a pendulum that takes 10 s to decay)
        rel = std[n] / abs(res.values[n])
        what = (idf.combination_text(combo), est, true, rel)
        assert abs(est / true - 1) < max(0.01, 4 * rel), what
        assert rel < 0.05, n
    assert {'I1', 'K1', 'T11'} <= set(res.held)


def test_a_free_run_with_the_estimate_follows_the_record(pitch_fit):
    rec, truth, res = pitch_fit
    x0 = [rec.y[0, 0] - res.values['encoder_offset_pitch'], 0, 0, 0, 0, 0, 0]
    yhat = idf.simulate(rec, res.values, x0, 'seed')
    assert idf.nrmse_fit(rec.y[:, 0], yhat[:, 0]) > 97.0
    nominal = dict(res.values, **{n: getattr(load_parameter_set('feedback_33_949'), n)
                                  for n in PARAMETER_NAMES})
    worse = idf.simulate(rec, nominal, x0, 'seed')
    assert idf.nrmse_fit(rec.y[:, 0], worse[:, 0]) < 90.0


def test_combinations_are_named_as_the_products_the_data_fix():
    c = idf.combinations(['b1', 'T10', 'Mg'], ['I1', 'I2', 'K1', 'K2', 'T11', 'T21'], 'seed')
    assert c['b1'] == {'b1': 1, 'I1': -1, 'K1': 1, 'T11': -1}
    assert idf.combination_text(c['T10']) == 'T10 / T11'
    assert idf.combination_text(c['Mg']) == 'Mg / I1'


def test_unexcited_parameters_are_named_in_a_one_line_error():
    rec, _ = pitch_record(6.0)
    unk = idf.unknowns(load_parameter_set('feedback_33_949'), [rec], 'seed')
    with pytest.raises(IdentificationError, match=r'do not excite a2, b2, B1phi.*--fix them'):
        fit([idf.Shooting.of(rec, 1.0, 2)], unk, 'seed')


def test_records_that_cannot_be_identified_from_are_refused():
    n = 1500
    stamps = (np.arange(n) * 1_000_000).astype(np.int64)
    with pytest.raises(IdentificationError, match='at least 2 s'):
        make_record('short', stamps, np.zeros((n, 2)), np.zeros((n, 2)))
    n = 3000
    stamps = (np.arange(n) * 1_000_000).astype(np.int64)
    with pytest.raises(IdentificationError, match='neither angle moved'):
        make_record('still', stamps, np.zeros((n, 2)), np.ones((n, 2)))
    y = np.column_stack([np.linspace(0, 0.3, n), np.zeros(n)])
    u = np.full((n, 2), np.nan)
    with pytest.raises(IdentificationError, match='no span'):
        make_record('no volts', stamps, y, u)
    rec = make_record('pitch', stamps, y, np.zeros((n, 2)))
    assert rec.locked == 'yaw' and rec.spans == [(0, n)]


def test_the_rotor_lags_filtered_over_the_record_are_the_model_s_rotor_states():
    """RotorLags (each filter once per batch, the initial states scaling a unit response)
    gives at the segments' starts the rotor states the plant's own RK4 step reaches from the
    same initial states and voltages, both fidelities, with a fractional delay."""
    from trms_plant.model import make_stepper
    rec, truth = pitch_record(4.0, 'full')
    sh = idf.Shooting.of(rec, 1.0, 1)
    values = dict(truth, **{'tau1_0@0': 0.3, 'tau2_0@0': -0.2, 'MR_0@0': 0.01,
                            'input_delay': 1.4})
    v = idf.motor_voltages(rec.u, values)
    for fidelity in ('seed', 'full'):
        got = idf.RotorLags([sh], fidelity).starts(0, values)
        step = make_stepper(idf.params_of(values), fidelity, 'pitch', 1e-3)
        x = (0.0, 0.0, 0.0, 0.0, 0.3, -0.2, 0.01 if fidelity == 'full' else 0.0)
        want = []
        for k in range(int(sh.starts[-1]) + 1):
            if k in sh.starts:
                want.append(x[4:7])
            x = step(x, float(v[0, k]), float(v[1, k]), (0.0,) * 4, rec.dt)
        want = np.array(want).T
        for i in range(3 if fidelity == 'full' else 2):
            assert np.allclose(got[i], want[i], rtol=1e-6, atol=1e-9), (fidelity, i)
        assert np.abs(got[0]).max() > 1e-3


def test_rotor_lags_kept_across_batches_give_the_same_states_and_forget_what_is_unused():
    """A fit keeps one RotorLags over its batches: a column met again is not filtered again
    and gives what a fresh one does; what two batches in a row did not use is dropped."""
    rec, truth = pitch_record(3.0, 'full')
    sh = idf.Shooting.of(rec, 1.0, 1)
    a = dict(truth, **{'tau1_0@0': 0.3, 'tau2_0@0': -0.2, 'MR_0@0': 0.01})
    b = dict(a, T10=a['T10'] * 1.01, dead_zone_main=0.05)
    kept = idf.RotorLags([sh], 'full')
    first = kept.starts(0, a)
    lags = {k: v for k, v in kept.cache.items() if k[0] in ('lag', 'mr')}
    kept.next_batch()
    again = kept.starts(0, a)                       # from the batch before: no new filter
    assert all(kept.cache[k] is v for k, v in lags.items())
    assert all(np.array_equal(x, y) for x, y in zip(first, again))
    kept.next_batch()
    other = kept.starts(0, b)
    kept.next_batch()
    kept.starts(0, b)
    fresh_a, fresh_b = idf.RotorLags([sh], 'full'), idf.RotorLags([sh], 'full')
    fresh_a.starts(0, a)
    for x, y in zip(other, fresh_b.starts(0, b)):
        assert np.array_equal(x, y)
    only_a = set(fresh_a.cache) - set(fresh_b.cache)
    assert only_a and not only_a & (set(kept.cache) | set(kept.previous))
    assert not np.allclose(other[0], first[0])


def test_joined_segments_pin_the_thrust_curve_that_free_initial_states_blur(
        pitch_fit, monkeypatch):
    """The segments' initial states, fitted freely, are as many nuisance unknowns; joined by
    their continuity defects they stop being free, and the main rotor's thrust curve comes out
    nearer the truth with a tighter (and still honest) interval."""
    from trms_analysis import idfit
    rec, truth, joined = pitch_fit
    monkeypatch.setattr(idfit, 'CONTINUITY_ANGLE', 0.0)
    monkeypatch.setattr(idfit, 'CONTINUITY_RATE', 0.0)
    unk = idf.unknowns(load_parameter_set('feedback_33_949'), [rec], 'seed', fix=YAW_PARAMETERS)
    apart = fit([idf.Shooting.of(rec, 1.0, 2)], unk, 'seed')
    held = [g for g in idf.GAUGE if g in joined.held or g in YAW_PARAMETERS]
    combo = idf.combinations(['a1'], held, 'seed')['a1']
    true = idf.combination_value(combo, truth)
    err = {k: abs(idf.combination_value(combo, r.values) / true - 1) for k, r in
           (('joined', joined), ('apart', apart))}
    rel = {k: r.std()['a1'] / abs(r.values['a1']) for k, r in
           (('joined', joined), ('apart', apart))}
    assert err['joined'] < 0.5 * err['apart'] and err['joined'] < 3 * rel['joined'], (err, rel)
    assert rel['joined'] < 0.5 * rel['apart'], rel


def test_chord_steps_reach_the_optimum_a_fresh_jacobian_every_step_reaches(
        pitch_fit, monkeypatch):
    """The fit's chord steps (the Jacobian kept while the fit crawls) change its path, not
    where it ends: the same cost and estimate as linearizing before every step."""
    import trms_analysis.idfit as idfit_module
    rec, _, res = pitch_fit
    monkeypatch.setattr(idfit_module, 'CHORD_MAX', 0)
    start = load_parameter_set('feedback_33_949')
    unk = idf.unknowns(start, [rec], 'seed', fix=YAW_PARAMETERS)
    every = fit([idf.Shooting.of(rec, 1.0, 2)], unk, 'seed')
    assert res.converged and every.converged
    assert res.cost == pytest.approx(every.cost, rel=1e-9)
    std = every.std()
    for n in every.unknowns.free:
        assert abs(res.values[n] - every.values[n]) < 0.05 * std[n], n


def test_the_sampling_period_is_the_stamps_rate_not_their_median_step():
    """A rig-path bag's stamps follow the device's clock with a drift bound: a period and
    200 ppm per step, a step back every few seconds. The record's period is the samples'
    true one (not the median step, 200 ppm long), a lost sample counted as its two periods."""
    n = 20_000
    k = np.arange(n)
    device = k * 1_000_000                                  # the device's own instants
    lead = (k % 3000) * 200                                 # the bound's leak, reset
    stamps = (device + lead).astype(np.int64)
    stamps = np.delete(stamps, 7000)                        # one sample lost
    y = np.column_stack([0.1 * np.sin(k * 1e-3), np.zeros(n)])[np.arange(n) != 7000]
    rec = make_record('drifting', stamps, y, np.zeros((n - 1, 2)))
    # the slope through every stamp: within 3 ppm (the mean step is 20 ppm off here, and
    # a lost sample not counted would add 50 ppm)
    assert abs(rec.dt - 1e-3) < 3e-9
    assert abs((stamps[-1] - stamps[0]) / (n - 1) - 1e6) > 1e1
    assert float(np.median(np.diff(stamps))) == 1_000_200.0


@pytest.mark.parametrize('decay', [0.0, 0.5, 0.97, 0.999, 0.99999, 1.0])
def test_the_first_order_recursion_and_the_local_cubic_are_scipy_s_filters(decay):
    """The two filters identification runs in numpy (scipy.signal costs most of a second to
    import) give scipy's results to rounding, across block joins and every decay a lag has."""
    from scipy.signal import lfilter, savgol_filter
    x = np.random.default_rng(4).normal(size=(7001, 2))
    for col in x.T:
        ref = lfilter([1.0], [1.0, -decay], col)
        assert np.max(np.abs(first_order(col, decay) - ref)) <= 1e-13 * np.max(np.abs(ref))
    y = np.cumsum(x, axis=0) * 1e-3
    ref = (y - savgol_filter(y, 31, 3, axis=0))[15:-15]
    assert np.max(np.abs(cubic_residuals(y, 31) - ref)) < 1e-12


def test_a_span_that_starts_at_rest_leaves_the_gauss_newton_step_sane():
    """The yaw at rest sits inside its Coulomb friction's smoothing, where its initial rate
    dies within milliseconds: the rate's column is tiny there and grows a hundredfold out of
    it. Left free, the undamped Gauss-Newton step from the truth itself moved that rate by a
    tenth of a rad/s and raised the cost a thousandfold (so the damping stayed high and the
    fit crawled short of its optimum); held at rest, the step stays near the truth."""
    from trms_analysis import idfit
    from trms_analysis.idnormal import lm_step, normal_equations
    plant = TrmsPlant(PlantConfig.from_mapping(dict(
        parameter_set='feedback_33_949', fidelity='full', noise_std=5e-4,
        counts_per_turn=4096)), np.random.default_rng(2))
    n = 6000
    t = np.arange(n) * 1e-3
    on = t >= 2.0                   # both rotors off for two seconds: the beam at rest
    u = np.column_stack([np.where(on, 0.6 * np.sin(2.3 * t) + 0.4 * np.sin(5.1 * t), 0.0),
                         np.where(on, 0.5 * np.sin(3.1 * t) + 0.4 * np.sin(7.3 * t), 0.0)])
    rec, states = record_of_plant('rest', plant, u)
    fixed = [p for p in list(PARAMETER_NAMES) + list(idf.IMPERFECTIONS)
             if p not in ('b2', 'B1phi', 'B2phi')]
    unk = idf.unknowns(plant.params, [rec], 'full', fix=fixed)
    sh = idf.Shooting.of(rec, 1.0, 1)
    prob = idfit._Problem([sh], unk, 'full', 1e-3, True)
    delta = np.zeros(len(unk.free))
    locs = [states[sh.starts, :4]]                  # the truth's, the first segment at rest
    lin = prob.linearize(delta, locs)
    cost = idfit._cost([(blk[0], blk[3]) for blk in lin])
    locs, cost, lin = prob.at_rest(lin, delta, locs, cost)
    dg, dl = lm_step(normal_equations(lin, len(unk.free), prob.hold), 0.0, locs, delta,
                     np.full(len(delta), -np.inf))
    after = idfit._cost(prob.residuals(delta + dg, [lc + d for lc, d in zip(locs, dl)]))
    assert abs(dl[0][0, 3]) < 1e-3, dl[0][0]
    assert after < 1.1 * cost, (cost, after)
