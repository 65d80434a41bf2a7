"""``trms reproduce``: the paper's simulation cases in process, in one report beside the
paper's printed tables (no ROS: the in-process engine, which the graph equals).

Cases: 4.1 (steps from t = 0) without and with its rotor disturbance, 4.2 (sines), 4.3
(prefiltered steps) and 4.4.1 (multisine), as the scenarios under ``config/scenarios`` define
them (their descriptions say what was scaled to the rig and why); laws SMC, ISMC and TSMC;
control from the true state, the observer and the URED. The report (``report.md`` and one
figure per case) has Table 4 (transient figures of case 4.1) and Table 6 (indices) in the
paper's shape with its printed values (``config/paper/tables.yaml``) beside ours, the control
bounds from each state source, and one line per claim of the paper with a verdict and the
numbers behind it.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from trms_analysis import metrics as M
from trms_analysis.report import AXES, axis_metrics
from trms_common.config import config_dir, load_yaml, scenario_path
from trms_engines.engine import run_once
from trms_engines.run_config import RunConfig


LAWS = ('smc', 'ismc', 'tsmc')     # the paper's (the controller offers STA too)
SOURCES = ('truth', 'observer', 'ured')
DISTURBANCE_AT = 5.0        # case 4.1's rotor impulses
# The control bounds (docs/estimation.md): settling (2 % band) and |u| limit in s and V,
# overshoot, steady-state error and end error in % of the step, chattering in V/s.
BOUNDS = {'settling_time': 6.0, 'overshoot_pct': 5.0, 'steady_state_error_pct': 1.0,
          'chattering_tv': 20.0, 'end_error_pct': 2.0, 'u_max': 2.5}


@dataclass(frozen=True)
class Case:
    """One of the paper's cases: its key (4.1, 4.1d, ...), the scenario, whether its disturbance
    is on, its title."""
    key: str
    scenario: str
    disturbed: bool = True
    title: str = ''


CASES = (Case('4.1', 'case41_step_disturbance', False, '4.1: steps, no disturbance'),
         Case('4.1d', 'case41_step_disturbance', True, '4.1: steps, rotor impulses at 5 s'),
         Case('4.2', 'case42_sine', True, '4.2: sines'),
         Case('4.3', 'case43_step', True, '4.3: prefiltered steps'),
         Case('4.4.1', 'case441_multisine', True, '4.4.1: multisine'))
QUICK = (('4.3',), ('ismc',), ('truth',))      # the short form CI runs


def case(key: str) -> Case:
    """The case of ``key``."""
    return next(c for c in CASES if c.key == key)


def scenario_for(c: Case, law: str, source: str) -> RunConfig:
    """The run of the case's scenario with ``law`` from ``source`` (its disturbance removed
    for an undisturbed case)."""
    d = copy.deepcopy(load_yaml(scenario_path(c.scenario)))
    d['controller'].update(law=law, source=source)
    if not c.disturbed:
        d['plant'].pop('disturbances', None)
    return RunConfig.from_mapping(d, c.scenario)


def step_of(config: RunConfig) -> tuple | None:
    """(t0, (pitch amplitude, yaw amplitude)) when both references are one step each."""
    steps = []
    for axis in AXES:
        segs = config.reference.get(axis) or []
        if len(segs) != 1 or segs[0].get('kind') != 'step':
            return None
        steps.append((float(segs[0].get('t0', 0.0)), float(segs[0]['amplitude'])))
    return steps[0][0], (steps[0][1], steps[1][1])


def bound_checks(r, t_step: float, amps, disturbance_at: float | None = None) -> dict:
    """Per axis, the value of each bounded figure of a step run (keys of :data:`BOUNDS`):
    the step's settling, overshoot and steady-state error, the chattering and max |u|; with
    ``disturbance_at``, the step is judged before that instant, and the end error (the
    disturbance rejected over the last second) is checked too."""
    tail = r.t >= r.t[-1] - 1.0
    out = {}
    for i, name in enumerate(AXES):
        y, amp, u = r.truth[:, 2 * i], amps[i], r.command[:, i]
        settling, _, overshoot, sse = transient(r, t_step, amp, i, until=disturbance_at)
        checks = {'settling_time': settling, 'overshoot_pct': overshoot,
                  'steady_state_error_pct': 100 * sse / abs(amp),
                  'chattering_tv': M.chattering_tv(r.t, u),
                  'u_max': float(np.max(np.abs(u)))}
        if disturbance_at is not None:
            checks['end_error_pct'] = 100 * np.max(np.abs(y[tail] - amp)) / abs(amp)
        out[name] = checks
    return out


def out_of_bounds(key: str, value: float) -> bool:
    """Whether a figure of :func:`bound_checks` breaks its bound (NaN, never settled, does)."""
    return value > BOUNDS[key] if key == 'u_max' else not value < BOUNDS[key]


def violations(checks: dict, keys=tuple(BOUNDS)) -> list:
    """[(axis, key, value)]: the figures of :func:`bound_checks` out of their bounds, among
    ``keys``."""
    return [(axis, key, v) for axis, figures in checks.items() for key, v in figures.items()
            if key in keys and out_of_bounds(key, v)]


def describe(bad: list) -> list:
    """:func:`violations` in words."""
    return [f'{axis} |u| {v:.3g} V' if key == 'u_max' else
            f'{axis} {key} {v:.3g} (bound {BOUNDS[key]:g})' for axis, key, v in bad]


def bound_failures(r, t_step: float, amps, disturbance_at: float | None = None) -> list:
    """What of a step run is out of the control bounds, in words (empty: all within)."""
    return describe(violations(bound_checks(r, t_step, amps, disturbance_at)))


def run_all(cases, laws, sources, progress: Callable | None = None) -> dict:
    """(case key, law, source) -> (RunConfig, RunResult)."""
    jobs = [(c, law, src) for c in cases for law in laws for src in sources]
    out = {}
    for k, (c, law, src) in enumerate(jobs):
        if progress:
            progress(k, len(jobs), f'{c.key} {law} {src}')
        config = scenario_for(c, law, src)
        out[(c.key, law, src)] = (config, run_once(config))
    if progress:
        progress(len(jobs), len(jobs), 'done')
    return out


# -- the paper's tables, ours beside -----------------------------------------------------------
def transient(r, t0: float, amp: float, axis: int, until: float | None = None) -> tuple:
    """(settling s, rise s, overshoot %, steady-state error rad) of one axis's step: the step
    figures over the run (or before ``until``), the error as the mean |y - step| over the run's
    last second."""
    y = r.truth[:, 2 * axis]
    w = r.t < until if until is not None else slice(None)
    m = M.step_metrics(r.t[w], y[w], t0, 0.0, amp)
    tail = r.t >= r.t[-1] - 1.0
    return (m['settling_time'], m['rise_time'], m['overshoot_pct'],
            float(np.mean(np.abs(y[tail] - amp))))


def indices(r, axis: int) -> tuple:
    """Table 6's columns for one axis: ISE, IAE, ITSE, ITAE, ||u||, u_avg, e_rms, e_MAE."""
    m = axis_metrics(r.t, r.truth[:, 2 * axis], r.reference[:, axis, 0], r.command[:, axis])
    span = float(r.t[-1] - r.t[0]) or 1.0
    return (m['ISE'], m['IAE'], m['ITSE'], m['ITAE'], m['u_norm'], m['u_mean_abs'],
            m['e_rms'], m['IAE'] / span)


def _f(v, digits=3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return 'never' if v is not None else '-'
    return f'{v:.{digits}g}'


def table4(results, paper) -> str:
    """Table 4's shape (step figures without and with the disturbance), the paper's printed
    values beside ours, as Markdown."""
    head = ('| law | axis | | settling (s) | rise (s) | overshoot (%) | e_ss (rad) '
            '| settling, disturbed | rise | overshoot | e_ss |\n'
            '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    rows = [head]
    for law in LAWS:
        if (('4.1', law, 'truth') not in results
                and ('4.1d', law, 'truth') not in results):
            continue
        for i, axis in enumerate(AXES):
            ours = []
            for key in ('4.1', '4.1d'):
                got = results.get((key, law, 'truth'))
                if got is None:
                    ours += [None] * 4
                    continue
                t0, amps = step_of(got[0])
                ours += list(transient(got[1], t0, amps[i], i))
            p = paper['table4'][law][axis]
            rows.append(f'| {law} | {axis} | ours | ' + ' | '.join(_f(v) for v in ours) + ' |')
            rows.append('| | | paper | ' + ' | '.join(_f(v) for v in p['without'] + p['with'])
                        + ' |')
    return '\n'.join(rows)


TABLE6_COLUMNS = ('ISE', 'IAE', 'ITSE', 'ITAE', 'u_norm', 'u_avg', 'e_rms', 'e_MAE')


def table6(results, paper, key: str = '4.1d') -> str:
    """Table 6's shape (error indices and control energy of case ``key``), the paper's beside
    ours, as Markdown."""
    rows = ['| law | axis | | ' + ' | '.join(TABLE6_COLUMNS) + ' |',
            '| --- | --- | --- |' + ' --- |' * len(TABLE6_COLUMNS)]
    for law in LAWS:
        got = results.get((key, law, 'truth'))
        if got is None:
            continue
        for i, axis in enumerate(AXES):
            rows.append(f'| {law} | {axis} | ours | '
                        + ' | '.join(_f(v) for v in indices(got[1], i)) + ' |')
            rows.append('| | | paper | ' + ' | '.join(_f(v) for v in paper['table6'][law][axis])
                        + ' |')
    return '\n'.join(rows)


def bounds_table(results) -> str:
    """The control bounds per case, law and state source, as Markdown."""
    rows = ['| case | law | truth | observer | ured |', '| --- | --- | --- | --- | --- |']
    for key in ('4.1d', '4.3'):
        for law in LAWS:
            cells = []
            for src in SOURCES:
                got = results.get((key, law, src))
                if got is None:
                    cells.append('-')
                    continue
                t0, amps = step_of(got[0])
                bad = bound_failures(got[1], t0, amps,
                                     DISTURBANCE_AT if key == '4.1d' else None)
                cells.append('within' if not bad else '; '.join(bad))
            if any(c != '-' for c in cells):
                rows.append(f'| {case(key).key} | {law} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(rows)


# -- the paper's claims ------------------------------------------------------------------------
def _settle(results, key, law, axis):
    config, r = results[(key, law, 'truth')]
    t0, amps = step_of(config)
    return transient(r, t0, amps[axis], axis)[0]


def _faster(a, b):
    return not math.isnan(a) and (math.isnan(b) or a < b)


def claims(results) -> list:
    """(claim, verdict, evidence): verdict 'held', 'not held' or 'not run' (the runs it needs
    are not in ``results``)."""
    out = []

    def claim(text, needs, judge):
        if not all(n in results for n in needs):
            out.append((text, 'not run', ''))
            return
        held, why = judge()
        out.append((text, 'held' if held else 'not held', why))

    _settling_claims(claim, results)
    _chattering_and_error_claims(claim, results)
    _indices_energy_and_estimate_claims(claim, results)
    return out


def _settling_claims(claim, results) -> None:
    """Table 4's order of the laws' settling with the disturbance."""
    for fast, slow in (('ismc', 'smc'), ('tsmc', 'smc'), ('ismc', 'tsmc')):
        def judge(fast=fast, slow=slow):
            a = [_settle(results, '4.1d', fast, i) for i in (0, 1)]
            b = [_settle(results, '4.1d', slow, i) for i in (0, 1)]
            return (all(_faster(x, y) for x, y in zip(a, b)),
                    f'settling with the disturbance, pitch / yaw: {fast} {_f(a[0])} / '
                    f'{_f(a[1])} s, {slow} {_f(b[0])} / {_f(b[1])} s')
        claim(f'{fast.upper()} settles faster than {slow.upper()} with the disturbance '
              '(Table 4)', [('4.1d', fast, 'truth'), ('4.1d', slow, 'truth')], judge)


def _chattering_and_error_claims(claim, results) -> None:
    """The chattering of SMC removed, ISMC's steady-state error."""
    runs = [k for k in results if k[2] == 'truth' and k[1] == 'smc']

    def chatter():
        worst = []
        for key, _, _ in runs:
            tv = {law: [M.chattering_tv(results[(key, law, 'truth')][1].t,
                                        results[(key, law, 'truth')][1].command[:, i])
                        for i in (0, 1)] for law in LAWS if (key, law, 'truth') in results}
            ratio = max(tv[law][i] / tv['smc'][i] for law in ('ismc', 'tsmc') if law in tv
                        for i in (0, 1))
            worst.append((ratio, key, tv))
        ratio, key, tv = max(worst)
        return (ratio <= 0.2, f'largest ratio of ISMC or TSMC chattering (total variation of u) '
                f'to SMC\'s: {ratio:.2g}, case {key} (SMC {_f(tv["smc"][0])} / '
                f'{_f(tv["smc"][1])} V/s pitch / yaw)')
    claim('ISMC and TSMC remove the chattering of SMC (Figures 11-12, 17-18)',
          [('4.3', law, 'truth') for law in LAWS], chatter)

    def zero_sse():
        errs = []
        for key in ('4.1', '4.1d', '4.3'):
            if (key, 'ismc', 'truth') in results:
                config, r = results[(key, 'ismc', 'truth')]
                t0, amps = step_of(config)
                errs += [transient(r, t0, amps[i], i)[3] for i in (0, 1)]
        return (max(errs) < 1e-3, f'largest steady-state error of ISMC on the step cases: '
                f'{max(errs):.2g} rad')
    claim('ISMC tracks with almost zero steady-state error (Table 4)',
          [('4.3', 'ismc', 'truth')], zero_sse)


def _indices_energy_and_estimate_claims(claim, results) -> None:
    """Table 6's indices and energy, and the bounds from the estimators."""
    def lower_indices():
        worse = []
        for i, axis in enumerate(AXES):
            a = indices(results[('4.1d', 'ismc', 'truth')][1], i)
            b = indices(results[('4.1d', 'smc', 'truth')][1], i)
            worse += [f'{axis} {n}' for n, x, y in zip(TABLE6_COLUMNS[:4], a, b) if not x < y]
        return (not worse, 'all four lower on both axes' if not worse
                else 'not lower: ' + ', '.join(worse))
    claim('ISMC has lower ISE, IAE, ITSE and ITAE than SMC (Table 6)',
          [('4.1d', 'ismc', 'truth'), ('4.1d', 'smc', 'truth')], lower_indices)

    def energy():
        e = {law: sum(M.u_energy(results[('4.1d', law, 'truth')][1].t,
                                 results[('4.1d', law, 'truth')][1].command[:, i])
                      for i in (0, 1)) for law in LAWS}
        return (e['ismc'] < e['smc'] and e['ismc'] < e['tsmc'],
                'control energy (both inputs, V^2 s): ' + ', '.join(
                    f'{law} {_f(v)}' for law, v in e.items()))
    claim('ISMC uses less control energy than SMC and TSMC (Table 6)',
          [('4.1d', law, 'truth') for law in LAWS], energy)

    def from_estimates():
        bad = []
        for key in ('4.1d', '4.3'):
            for law in ('ismc', 'tsmc'):
                for src in ('observer', 'ured'):
                    config, r = results[(key, law, src)]
                    t0, amps = step_of(config)
                    f = bound_failures(r, t0, amps, DISTURBANCE_AT if key == '4.1d' else None)
                    bad += [f'{key} {law} {src}: {x}' for x in f]
        return (not bad, 'every bound met' if not bad else '; '.join(bad))
    claim('ISMC and TSMC keep the control bounds from the observer and the URED (this '
          'project\'s bounds; the paper shows its observer in the loop, Figures 19-22)',
          [(k, law, src) for k in ('4.1d', '4.3') for law in ('ismc', 'tsmc')
           for src in ('observer', 'ured')], from_estimates)


# -- figures and the report --------------------------------------------------------------------
def figures(results, out: Path) -> list:
    """One figure per case (angles against references, voltages) into ``out``; the files."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    files = []
    for c in CASES:
        runs = {law: results[(c.key, law, 'truth')][1] for law in LAWS
                if (c.key, law, 'truth') in results}
        if not runs:
            continue
        fig, axs = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
        any_run = next(iter(runs.values()))
        for i, axis in enumerate(AXES):
            axs[0, i].plot(any_run.t, any_run.reference[:, i, 0], 'k--', lw=1, label='y_d')
            for law, r in runs.items():
                axs[0, i].plot(r.t, r.truth[:, 2 * i], lw=1, label=law)
                axs[1, i].plot(r.t, r.command[:, i], lw=0.6, label=law)
            axs[0, i].set_ylabel(f'{axis} (rad)')
            axs[1, i].set_ylabel(f'u{i + 1} (V)')
            axs[1, i].set_xlabel('t (s)')
        axs[0, 0].legend(fontsize=8)
        fig.suptitle(f'case {c.title} (true state)')
        fig.tight_layout()
        path = out / f'case_{c.key.replace(".", "_")}.png'
        fig.savefig(path, dpi=72)
        plt.close(fig)
        files.append(path)
    return files


def report(results, out: Path, wall_s: float) -> Path:
    """Write ``report.md`` (claims, tables, bounds, figures) into ``out``; its path."""
    paper = load_yaml(config_dir('trms_studies') / 'paper' / 'tables.yaml')
    figs = figures(results, out)
    lines = ['# The paper\'s simulation cases, reproduced', '',
             f'{len(results)} runs in process ({wall_s:.0f} s), 4096-count encoders, seed '
             'parameters. Generated by `trms reproduce`.', '', '## Claims', '']
    for text, verdict, why in claims(results):
        lines.append(f'- **{verdict}**: {text}' + (f'. {why}.' if why else '.'))
    lines += ['', '## Table 4: transient figures of case 4.1 (true state)', '',
              'Without and with the rotor disturbance (impulses on both rotor states at 5 s); '
              'settling to the 2 % band of the step, rise 10-90 %, e_ss the mean |error| over '
              'the last second, whole run.', '', table4(results, paper), '',
              '## Table 6: indices, case 4.1 with the disturbance (true state)', '',
              'Errors against y_d; ISE rad^2 s, IAE rad s, ITSE rad^2 s^2, ITAE rad s^2, '
              'u_norm = sqrt(int u^2) V s^0.5 (the paper\'s norm of u), u_avg = mean |u| V, '
              'e_MAE = mean |e|. The paper '
              'does not say which run its Table 6 is taken over, and prints its units '
              'inconsistently (`config/paper/tables.yaml`).', '', table6(results, paper), '',
              '## The control bounds from each state source', '',
              'Settling under 6 s, overshoot under 5 %, steady-state error under 1 % of the '
              'step, |u| <= 2.5 V, chattering under 20 V/s; case 4.1 judged on its step before '
              'the disturbance and on the disturbance rejected to within 2 % by the end.', '',
              bounds_table(results), '', '## What was scaled, and why', '']
    for c in CASES:
        if any(k[0] == c.key for k in results):
            what = load_yaml(scenario_path(c.scenario)).get('description', '')
            lines.append(f'- case {c.title}: {" ".join(str(what).split())}')
    lines += ['', '## Figures (true state)', '']
    lines += [f'![{p.stem}]({p.name})' for p in figs]
    path = out / 'report.md'
    path.write_text('\n'.join(lines) + '\n')
    return path


def reproduce(out: Path, quick: bool = False, progress: Callable | None = None) -> Path:
    """Run the cases (all, or the short form) and write the report into ``out``."""
    import time
    out.mkdir(parents=True, exist_ok=True)
    if quick:
        keys, laws, sources = QUICK
        cases = [case(k) for k in keys]
    else:
        cases, laws, sources = CASES, LAWS, SOURCES
    t0 = time.perf_counter()
    results = run_all(cases, laws, sources, progress)
    return report(results, out, time.perf_counter() - t0)
