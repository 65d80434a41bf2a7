"""``trms identify``: learn a rig's parameters from bags the graph recorded.

- the experiments: :mod:`trms_studies.identify_plan`.
- :func:`identify`: the grey-box fit (:mod:`trms_analysis.idfit`) of the model's own
  parameters to the bags' measured angles and applied voltages, then a free run of every bag
  from its first state (the fit in percent, MATLAB ``compare``'s), and the outputs:
  ``params.yaml`` (a parameter set as ``config/plant/*.yaml``), ``rig.yaml`` (scenario
  blocks: ``plant:``, the identified rig with its imperfections; ``controller:`` and
  ``estimator:``, the loop on the identified model), ``report.json``, ``report.md`` and
  figures.

Bad input is an :class:`~trms_analysis.idrecords.IdentificationError` before anything is
written; a fit that does not converge writes its report, marked as such.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from trms_analysis.identification import (GAUGE, IMPERFECTIONS, ROTOR_STARTS, Shooting, Unknowns,
                                          RotorLags, combination_text, combinations,
                                          nrmse_fit, params_of, simulate,
                                          unknowns)
from trms_analysis.idfit import covariance_at, fit
from trms_analysis.idrecords import SEGMENT_S, IdentificationError, read_record
from trms_analysis.idsignal import cubic_residuals
from trms_common.config import config_dir, load_yaml
from trms_plant.params import FIDELITIES, PARAMETER_NAMES, load_parameter_set

from .identify_report import figures, report_markdown

TIGHT_PCT = 1.0                 # a 95 % half-width within this (%): identified, not loosely
RATE_TOLERANCE = 1e-3           # bags whose sampling periods differ by more: refused
COARSE_ABOVE_S = 60.0           # more data than this: a first fit on a third of it
# At the estimate on all the data, the delay's undamped Gauss-Newton step (in periods) above
# which the whole delay is walked again on all of them: 0.41 and 0.50 where the walk on a
# third of the data had been a period off (2 of 40 noise draws), 0.014 at most in 3 others
DELAY_RECHECK = 0.25
MISMATCH_ABOVE = 1.5            # residuals above this many noise floors: not the rig's model


def initial_state(record, values: dict, fidelity: str, segment_s: float, decimate: int):
    """A record's first state for the identified model: (sample index, x0), its initial
    angles, rates and rotor states fitted with the parameters held to the whole record (as
    MATLAB ``compare`` estimates a free run's initial condition): first on the joined
    segments, then as the free run itself (single shooting from there). From the first
    seconds alone, the yaw's initial rate carries their noise, and a free run of an axis
    nothing restores integrates it: the fit then judged that start more than the model."""
    sh = Shooting.of(record, segment_s, decimate)
    start = {n: v for n, v in values.items() if '@' not in n}
    names = [f'{n}@0' for n in ROTOR_STARTS if not (fidelity == 'seed' and n == 'MR_0')]
    start.update({n: 0.0 for n in names})
    scale = {n: 0.1 for n in names}
    res = fit([sh], Unknowns(start, names, scale), fidelity, gauge=False,
              check_excited=False, max_iter=10)
    # then the free run itself from there: one segment over the record's first span, so
    # that no defect the joined segments kept is left for the free run to carry
    s0, s1 = record.spans[0]
    one = Shooting(record, np.array([s0]), (s1 - s0 - 1) // decimate * decimate, decimate)
    loc = res.locals[0][:1] if sh.starts[0] == s0 else None
    res = fit([one], Unknowns(dict(res.values), names, scale), fidelity, gauge=False,
              check_excited=False, max_iter=10, locs=None if loc is None else [loc])
    return first_state(RotorLags([one], fidelity), 0, res.values, res.locals[0][0])


def first_state(rotors: RotorLags, r: int, values: dict, loc) -> tuple:
    """(sample index, x0) of record ``r`` of ``rotors``' shots at its first segment's start:
    the angles and rates ``loc`` of that segment (a locked axis at its mean), the rotor
    states from the record's initial ones in ``values``."""
    sh = rotors.shots[r]
    record = sh.record
    rs = rotors.starts(r, values)
    x = [float(np.mean(record.y[:, 0]) - values['encoder_offset_pitch']), 0.0,
         float(np.mean(record.y[:, 1])), 0.0]
    q = 0
    for axis in record.free_axes:
        x[2 * axis], x[2 * axis + 1] = float(loc[q]), float(loc[q + 1])
        q += 2
    return int(sh.starts[0]), x + [float(rs[i][0]) for i in range(3)]


def free_run_fit(record, values, fidelity, segment_s, decimate, first=None) -> tuple:
    """(fit % per axis name, measured, simulated, first sample) of a free run of ``record``
    from ``first`` ((sample index, x0); default: :func:`initial_state`)."""
    a, x0 = first or initial_state(record, values, fidelity, segment_s, decimate)
    yhat = simulate(record, values, x0, fidelity, start=a)
    y = record.y[a:]
    fits = {name: (nrmse_fit(y[:, i], yhat[:, i]) if i in record.free_axes else None)
            for i, name in enumerate(('pitch', 'yaw'))}
    return fits, y, yhat, a


def _whiteness(residuals, record, lags: int = 20, every: int = 10) -> dict:
    """The largest autocorrelation of the fit's residuals at lags 1..``lags`` (every
    ``every``-th residual), against the 99 % bound 2.58 / sqrt(N)."""
    out = {}
    per_axis = residuals.reshape(residuals.shape[0], -1, len(record.free_axes))
    for a, axis in enumerate(record.free_axes):
        e = per_axis[:, ::every, a].ravel()
        e = e - e.mean()
        den = float(e @ e)
        rho = [float(e[:-k] @ e[k:]) / den for k in range(1, lags + 1)] if den > 0 else [0.0]
        bound = 2.58 / math.sqrt(e.size)
        out[('pitch', 'yaw')[axis]] = {'max_autocorrelation': max(abs(r) for r in rho),
                                       'bound_99pct': bound,
                                       'white': max(abs(r) for r in rho) <= bound}
    return out


def _noise_floor(record, window: int = 31) -> float:
    """The angles' measurement noise (rad), quantization included: their spread about a
    local cubic over ``window`` samples (the beam moves too slowly to leave anything else
    there), corrected for the cubic's four degrees of freedom."""
    e = cubic_residuals(record.y[:, list(record.free_axes)], window)
    return float(np.sqrt(np.mean(e * e) * window / (window - 4)))


def noise_floor(records) -> float:
    """The records' measurement noise (rad): the median of their :func:`_noise_floor`."""
    return float(np.median([_noise_floor(r) for r in records]))


def identify(bags, out: Path, *, fidelity: str = 'full', start: str = 'feedback_33_949',
             fix=(), validate=(), segment_s: float = SEGMENT_S, decimate: int = 1,
             max_iter: int = 40, progress=None, command: str = '') -> dict:
    """Fit the model to ``bags``, check it on ``validate``, write the outputs into ``out``.
    Returns the report; raises IdentificationError (nothing written) for bad input."""
    known = set(PARAMETER_NAMES) | set(IMPERFECTIONS)
    bad = [n for n in fix if n not in known]
    if bad:
        raise IdentificationError(f'--fix: unknown parameter(s) {", ".join(bad)}; known: '
                                  f'{", ".join(sorted(known))}')
    if fidelity not in FIDELITIES:
        raise IdentificationError(f'--fidelity: expected seed or full, got {fidelity!r}')
    records = [read_record(b, _label(b)) for b in bags]
    vrecords = [read_record(b, _label(b)) for b in validate]
    return identify_records(records, out, fidelity=fidelity, start=start, fix=fix,
                            validate=vrecords, segment_s=segment_s, decimate=decimate,
                            max_iter=max_iter, progress=progress, command=command,
                            sources={'bags': [str(b) for b in bags],
                                     'validation_bags': [str(b) for b in validate]})


def whole_delay(res, shots, scale: dict, fidelity: str, progress, max_iter: int,
                rough: bool = False):
    """The fit ``res`` (its delay continuous) again at whole delays, the best kept: a rig's
    delay is whole periods, and a fraction would linger in the rotor lags. The continuous
    estimate only brackets it (it can sit past the midpoint, or a whole period off: one rig
    of ten came out 1.45 for 2, another 1.13): the rest is fitted at the two whole numbers
    around it, then outwards from the better one while the cost falls, and the best kept
    (``rough``: fitted roughly once more from there, a start for a finer fit). Its interval
    is the continuous fit's. Each whole delay is fitted to convergence before the costs are
    compared: a period of delay moves the cost by a few units of chi-square, less than a
    rough fit leaves (compared rough, the delay was a period off in 4 of 40 noise draws)."""
    sd = res.std().get('input_delay')          # none if the fit held it
    d = res.values['input_delay']
    free = [n for n in res.unknowns.free if n != 'input_delay']
    tried = {}

    def at(whole: int):
        again = Unknowns(dict(res.values, input_delay=float(whole)), free, scale)
        return fit(shots, again, fidelity, progress=progress, gauge=False, check_excited=False,
                   locs=res.locals, max_iter=max_iter)
    lo = max(0, math.floor(d))
    for whole in (lo, max(math.ceil(d), lo + 1)):
        tried[whole] = at(whole)
    best = min(tried, key=lambda w: tried[w].cost)
    step = 1 if best == max(tried) else -1
    while best + step >= 0 and best + step not in tried:
        tried[best + step] = at(best + step)
        if tried[best + step].cost >= tried[best].cost:
            break
        best += step
    start = tried[best]
    out = fit(shots, Unknowns(dict(start.values), free, scale), fidelity, progress=progress,
              gauge=False, check_excited=False, locs=start.locals, max_iter=max_iter,
              rough=rough)
    out.converged = out.converged and res.converged
    out.held = dict(res.held, **out.held)
    out.iterations += res.iterations + sum(t.iterations for t in tried.values())
    out.evaluations += res.evaluations + sum(t.evaluations for t in tried.values())
    if sd is not None:
        out.earlier_std['input_delay'] = sd
    return out


def with_delay_interval(res, scale: dict, fidelity: str):
    """``res`` (its delay held at a whole number) with the covariance of every unknown and
    the delay at that point: one linearization with the delay free again (the delay's
    uncertainty widens the intervals of the unknowns it correlates with, as it should)."""
    unk = Unknowns(dict(res.values), list(res.unknowns.free) + ['input_delay'], scale)
    out = covariance_at(res.shots, unk, fidelity, res.locals)
    out.converged, out.held = res.converged, dict(res.held)
    out.iterations = res.iterations
    out.evaluations += res.evaluations
    return out


def identify_records(records, out: Path, *, fidelity: str = 'full',
                     start: str = 'feedback_33_949', fix=(), validate=(),
                     segment_s: float = SEGMENT_S, decimate: int = 1, max_iter: int = 40,
                     progress=None, command: str = '', sources: dict | None = None) -> dict:
    """:func:`identify` on records already read (:mod:`trms_analysis.idrecords`);
    ``sources`` (where the records came from) goes into the report as it stands."""
    t0 = time.perf_counter()
    params0 = load_parameter_set(start)
    vrecords = list(validate)
    dts = [r.dt for r in records + vrecords]
    if max(dts) > min(dts) * (1.0 + RATE_TOLERANCE):
        raise IdentificationError('the bags are sampled at different rates '
                                  f'({", ".join(f"{d:.6g}" for d in sorted(set(dts)))} s)')
    # one period for all: the records' own differ by their stamps' few ppm, each known as
    # well as a slope through its samples is (its variance as the cube of their number)
    dt = float(np.average(dts, weights=[float(len(r.y)) ** 3 for r in records + vrecords]))
    records = [replace(r, dt=dt) for r in records]
    vrecords = [replace(r, dt=dt) for r in vrecords]
    unk = unknowns(params0, records, fidelity, fix)
    shots = [Shooting.of(r, segment_s, decimate) for r in records]
    warm = sum(len(sh.starts) for sh in shots) * segment_s > COARSE_ABOVE_S
    if warm:
        # First on every third segment, integrated at 2 ms at least, from the start set:
        # most of the way at a sixth of the cost; then on all of them from there.
        coarse = [replace(c, starts=c.starts[::3])
                  for c in (Shooting.of(r, segment_s, max(decimate, 2)) for r in records)]
        first = fit(coarse, unk, fidelity, progress=progress, max_iter=min(max_iter, 25),
                    rough=True)
        # The whole delay searched on the same segments at the full rate (integrated at
        # 2 ms, the fit cannot tell a period of delay: it chose 1 for 0), and held in the
        # fine fit (a lag and a fractional delay look alike to the fit, which crawls between
        # them on the full data); its interval comes from the fine fit's point.
        delay = 'input_delay' in unk.free
        if delay:
            medium = [replace(sh, starts=sh.starts[::3]) for sh in shots]
            same = all(np.array_equal(m.starts, c.starts) for m, c in zip(medium, coarse))
            first = whole_delay(first if same else replace(first, locals=None), medium,
                                unk.scale, fidelity, progress, min(max_iter, 25), rough=True)
        unk = Unknowns(dict(unk.start, **first.values),
                       [n for n in unk.free if not (delay and n == 'input_delay')], unk.scale)
    res = fit(shots, unk, fidelity, progress=progress, max_iter=max_iter, warm=warm)
    if warm:
        res.iterations += first.iterations
        res.evaluations += first.evaluations
        if delay:
            res = with_delay_interval(res, unk.scale, fidelity)
            step = res.newton.get('input_delay', 0.0)
            # (not for a model that is not the rig's: there the delay stands in for what
            # the model lacks, and a walk on all the data cost minutes)
            if abs(step) > DELAY_RECHECK and res.sigma <= MISMATCH_ABOVE * noise_floor(records):
                # the walk on a third of the segments was a period off (there a period
                # moves the cost by a few units of chi-square): on all of them the delay's
                # optimum lies towards a neighbour, so the walk again, on all of them
                res = whole_delay(replace(res, values=dict(
                    res.values, input_delay=res.values['input_delay'] + step)), shots,
                    unk.scale, fidelity, progress, max_iter)
                res = with_delay_interval(res, unk.scale, fidelity)
    elif 'input_delay' in res.unknowns.free:
        res = whole_delay(res, shots, unk.scale, fidelity, progress, max_iter)
    v = res.values
    report = _report(res, params0, records, vrecords, fidelity, segment_s, decimate, fix)
    report.update(wall_s=round(time.perf_counter() - t0, 2), command=command, **(sources or {}))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ident = params_of(v, name=f'identified from {", ".join(r.name for r in records)}')
    (out / 'params.yaml').write_text(
        '# Identified by trms identify (report.md); usable as a parameter_set.\n'
        + yaml.safe_dump({'name': ident.name,
                          **{n: float(getattr(ident, n)) for n in PARAMETER_NAMES}},
                         sort_keys=False))
    (out / 'rig.yaml').write_text(RIG_YAML_HEADER + yaml.safe_dump(
        rig_blocks(str((out / 'params.yaml').resolve()), fidelity, v), sort_keys=False))
    curves = report.pop('_curves')
    (out / 'report.json').write_text(json.dumps(report, indent=1))
    (out / 'report.md').write_text(report_markdown(report))
    figures(curves, out)
    return report


RIG_YAML_HEADER = '''\
# The identified rig as scenario blocks (trms identify):
# - plant: the rig itself, to simulate it (trms run, trms tune, trms montecarlo); the yaw's
#   zero is arbitrary (0);
# - controller, estimator: the loop on the identified model, its actuator compensated by the
#   controller and modelled by the observer; copy them into a scenario that runs the rig
#   (settings from config/identification.yaml).
'''


def rig_blocks(parameter_set: str, fidelity: str, v: dict) -> dict:
    """rig.yaml's scenario blocks from the identified values ``v``."""
    def actuator() -> dict:         # one copy per block (a YAML file without anchors)
        return {'dead_zone': [_r(v['dead_zone_main']), _r(v['dead_zone_tail'])],
                'voltage_offset': [_r(v['voltage_offset_main']), _r(v['voltage_offset_tail'])]}
    model = {'parameter_set': parameter_set, 'model_fidelity': fidelity}
    loop = load_yaml(config_dir('trms_studies') / 'identification.yaml') or {}
    return {'plant': {'parameter_set': parameter_set, 'fidelity': fidelity, **actuator(),
                      'encoder_offset': [_r(v['encoder_offset_pitch']), 0.0],
                      'input_delay': int(v['input_delay'])},
            'controller': {'source': 'observer', **model, **actuator()},
            'estimator': {**(loop.get('estimator') or {}), **model, **actuator()}}


def _tight(name: str, estimate: float) -> float:
    """The largest 95 % half-width of an unknown the report calls identified: 1 % of a
    physical parameter (of its combination), 0.01 V of a dead zone or offset, 0.002 rad of
    an encoder's zero, half a period of the delay."""
    if name == 'input_delay':
        return 0.5
    if name.startswith('encoder_offset'):
        return 0.002
    if name in IMPERFECTIONS:
        return 0.01
    return TIGHT_PCT / 100.0 * abs(estimate)


def _r(x) -> float:
    return round(float(x), 6)


def _label(bag) -> str:
    p = Path(bag)
    return p.parent.name if p.name == 'bag' else p.stem


def _report(res, params0, records, vrecords, fidelity, segment_s, decimate, fix) -> dict:
    v, std = res.values, res.std()
    physical = [n for n in res.unknowns.free if '@' not in n and n not in IMPERFECTIONS]
    combos = combinations(physical, [g for g in GAUGE if g in res.held or g in fix], fidelity)
    params = {}
    start = params0.as_dict()
    for n in list(PARAMETER_NAMES) + list(IMPERFECTIONS):
        s = float(start.get(n, 0.0))
        if n in std:
            e, sd = float(v[n]), std[n]
            combo = combos.get(n, {n: 1})
            tight = 1.96 * sd <= _tight(n, e)
            params[n] = {'estimate': e, 'ci95': [e - 1.96 * sd, e + 1.96 * sd], 'start': s,
                         'identifiable': tight, 'combination': combination_text(combo),
                         'exponents': combo}
            if not tight:
                params[n]['loosely'] = ('estimated, but the data pin it only to +-'
                                        + (f'{100 * 1.96 * sd / abs(e):.2g} %' if n not in
                                           IMPERFECTIONS else f'{1.96 * sd:.2g}')
                                        + ' (95 %)')
        else:
            why = res.held.get(n) or ('fixed (--fix)' if n in fix else
                                      'not in the ' + fidelity + ' model')
            params[n] = {'estimate': float(v.get(n, s)), 'ci95': None, 'start': s,
                         'identifiable': False, 'held_because': why}
    fits, vfits, curves = {}, {}, {}
    # a fitted record's first state is the fit's own (its segments joined over the whole
    # record); a validation record's is fitted to it, the parameters held
    rotors = RotorLags(res.shots, fidelity)
    firsts = [first_state(rotors, i, v, res.locals[i][0]) for i in range(len(records))]
    for target, recs, first in ((fits, records, firsts),
                                (vfits, vrecords, [None] * len(vrecords))):
        for r, f0 in zip(recs, first):
            f, y, yhat, a = free_run_fit(r, v, fidelity, segment_s, decimate, f0)
            target[r.name] = f
            every = max(1, len(y) // 2000)
            curves[r.name] = {'t': (r.t[a:][::every]).tolist(), 'y': y[::every].tolist(),
                              'yhat': yhat[::every].tolist(), 'free': list(r.free_axes)}
    noise = noise_floor(records)
    whiteness = {r.name: _whiteness(rr, r) for r, rr in zip(records, res.residuals)}
    mismatch = res.sigma > MISMATCH_ABOVE * noise
    return {'fidelity': fidelity, 'start': params0.name, 'converged': bool(res.converged),
            'iterations': res.iterations, 'model_evaluations': res.evaluations,
            'parameters': params, 'fit_pct': fits, 'validation_fit_pct': vfits,
            'residual_rms_rad': res.sigma, 'noise_floor_rad': noise,
            'structural_mismatch': bool(mismatch), 'whiteness': whiteness,
            'locked': {r.name: r.locked for r in records + vrecords}, '_curves': curves}
