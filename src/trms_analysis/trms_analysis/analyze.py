"""``trms analyze``: a bag's per-axis metrics, timing, JSON and figures."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .bag import Bag, BagError, read_bag, run_data, timing
from .report import AXES, format_table, run_metrics


def _window(spec: str | None):
    if not spec:
        return None
    try:
        lo, hi = spec.split(':')
        return (float(lo) if lo else -math.inf, float(hi) if hi else math.inf)
    except ValueError:
        raise BagError(f'--window: expected T0:T1 in seconds, got {spec!r}') from None


def analyze(path, *, window: str | None = None, u_max: float = 2.5, progress=None) -> dict:
    """Metrics (per axis) and timing of a bag; raises BagError with a one-line reason.
    ``progress(done_bytes, total_bytes)`` follows the reading of the file."""
    bag = read_bag(path, progress)
    data = run_data(bag)
    w = _window(window)
    sel = data.complete()
    if w is not None:
        sel &= (data.t >= w[0]) & (data.t <= w[1])
    if sel.sum() < 10:
        raise BagError(f'{path}: fewer than 10 complete samples in the window')
    m = run_metrics(data.t[sel], data.angles()[sel], data.reference[sel], data.applied[sel],
                    u_max)
    m['timing'] = timing(bag)
    m['bag'] = {'path': str(path), 'samples': int(len(data)), 'finalized': bag.finalized,
                'truncated': bag.truncated,
                'recovered_until_s': (data.t[-1] if bag.truncated else None)}
    return m, data, bag


def jsonable(v):
    """Nested dicts and lists with non-finite floats as null (JSON has no NaN)."""
    if isinstance(v, dict):
        return {k: jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def write_json(obj, path) -> None:
    """``obj`` as indented JSON at ``path`` (numpy values and NaN made JSON's)."""
    Path(path).write_text(json.dumps(jsonable(obj), indent=2, default=str) + '\n')


def _two_axis_figure(ylabels):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    for ax, axis in zip(axes, AXES):
        ax.set_ylabel(f'{axis}\n{ylabels}')
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel('t (s)')
    return plt, fig, axes


def _save(plt, fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot(data, bag: Bag, out_dir) -> list:
    """PNG figures: angle vs reference, error, control input, sliding variables."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t, angle = data.t, data.angles()
    files = []
    for name, series, ylabel in (
            ('angles', [(angle, 'true angle' if data.has_truth else 'measured'),
                        (data.reference, 'reference')], 'angle (rad)'),
            ('error', [(angle - data.reference, 'error')], 'error (rad)'),
            ('input', [(data.applied, 'applied voltage')], 'u (V)')):
        plt, fig, axes = _two_axis_figure(ylabel)
        for i, ax in enumerate(axes):
            for arr, label in series:
                ax.plot(t, arr[:, i], label=label, lw=1)
        axes[0].legend(loc='best')
        files.append(_save(plt, fig, out / f'{name}.png'))
    states = bag.batches('/trms/controller/state')
    if states:
        # One batch when the layout never changed; the first layout's labels otherwise.
        labels = [d.label for d in states[0][1].layout.dim]
        arr = np.vstack([np.atleast_2d(np.asarray(b.data, dtype=float)).T for _, b in states
                         if len(b.data) == len(labels)])
        plt, fig, axes = _two_axis_figure('sliding variable s')
        for i, axis in enumerate(AXES):
            if f's_{axis}' in labels:
                axes[i].plot(arr[:, 0] - arr[0, 0], arr[:, labels.index(f's_{axis}')], lw=1)
        files.append(_save(plt, fig, out / 'sliding.png'))
    return files


TIMING_KEYS = ('mode', 'latency_p50_us', 'latency_p99_us', 'latency_max_us', 'on_time_fraction',
               'wall_per_step_p50_us', 'wall_per_step_p99_us', 'real_time_factor',
               'deadline_misses', 'gaps')


def timing_table(t: dict) -> str:
    """The timing of a run (``trms_analysis.bag.loop_timing``): the figures its mode has, and
    the clock they are on."""
    rows = [f'{k:<22}{t[k]:>14.4g}' if isinstance(t[k], float) else f'{k:<22}{t[k]:>14}'
            for k in TIMING_KEYS if k in t]
    if 'clock' in t:
        rows.append(f'({t["clock"]})')
    return '\n'.join(rows)


def print_report(metrics: dict, title: str) -> None:
    """The metrics table and the timing table of a bag's analysis, on stdout."""
    print(format_table({a: metrics[a] for a in AXES}, title))
    print('\ntiming (from the bag)')
    print(timing_table(metrics['timing']))


COMPARE_COLUMNS = ('settling_time', 'rise_time', 'overshoot_pct', 'steady_state_error', 'IAE',
                   'ISE', 'ITAE', 'ITSE', 'chattering_tv', 'u_energy')


def label_of(path) -> str:
    """A bag's label: the law and scenario from the run's summary.json, else the folder name."""
    p = Path(path)
    summary = p.parent / 'summary.json'
    if summary.is_file():
        try:
            s = json.loads(summary.read_text())
            return f'{s.get("law", "?")} ({s.get("scenario", p.parent.name)})'
        except (ValueError, OSError):
            pass
    return p.parent.name if p.name == 'bag' else p.name


def compare(paths, *, window: str | None = None) -> list:
    """[(label, metrics, data, bag)] for each bag, in order."""
    out = []
    for p in paths:
        m, data, bag = analyze(p, window=window)
        out.append((label_of(p), m, data, bag))
    return out


def compare_table(rows) -> str:
    """Markdown table in the shape of the paper's Table 4: one row per law and angle."""
    head = '| control | angle | ' + ' | '.join(COMPARE_COLUMNS) + ' |'
    lines = [head, '|' + ' --- |' * (len(COMPARE_COLUMNS) + 2)]
    for label, m, _, _ in rows:
        for axis in AXES:
            vals = []
            for k in COMPARE_COLUMNS:
                v = m[axis][k]
                vals.append('n/a' if isinstance(v, float) and not math.isfinite(v) else f'{v:.4g}')
            lines.append(f'| {label} | {axis} | ' + ' | '.join(vals) + ' |')
    return '\n'.join(lines)


# The metrics of the bar chart beside the overlays: how fast, how far off, how hard.
BAR_METRICS = ('settling_time', 'overshoot_pct', 'IAE', 'ITAE', 'chattering_tv', 'u_energy')


def metric_bars(rows, keys=BAR_METRICS) -> np.ndarray:
    """(runs, axes, metrics) array of what the bar chart draws (NaN where undefined)."""
    return np.array([[[float(m[axis][k]) for k in keys] for axis in AXES]
                     for _, m, _, _ in rows])


def compare_bars(rows, path: Path, keys=BAR_METRICS) -> Path:
    """One panel per metric, a bar per run and axis; a log scale where the runs differ by
    more than a hundredfold (a sign law's chattering beside a smooth one's)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    vals = metric_bars(rows, keys)
    fig, axes = plt.subplots(2, (len(keys) + 1) // 2, figsize=(11, 5.5))
    width = 0.8 / len(rows)
    for j, (ax, key) in enumerate(zip(axes.flat, keys)):
        for r, (label, _, _, _) in enumerate(rows):
            ax.bar(np.arange(len(AXES)) + (r - (len(rows) - 1) / 2) * width, vals[r, :, j],
                   width, label=label)
        ax.set_xticks(range(len(AXES)), AXES)
        ax.set_xlim(-0.5, len(AXES) - 0.5)
        ax.set_title(key, fontsize=9)
        finite = vals[:, :, j][np.isfinite(vals[:, :, j]) & (vals[:, :, j] > 0)]
        if finite.size and finite.max() > 100 * finite.min():
            ax.set_yscale('log')
        if not np.isfinite(vals[:, :, j]).any():
            ax.text(0.5, 0.5, 'undefined in every run', ha='center', va='center',
                    transform=ax.transAxes, fontsize=8, color='0.4')
            ax.set_yticks([])
        ax.grid(True, axis='y', alpha=0.3)
    for ax in list(axes.flat)[len(keys):]:
        ax.set_visible(False)
    axes.flat[0].legend(loc='best', fontsize=7)
    return _save(plt, fig, path)


def compare_plots(rows, out_dir) -> list:
    """Overlay figures (the shape of the paper's Figures 5-18): angles and inputs per axis;
    and a bar chart of the metrics per run (:func:`compare_bars`)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = [compare_bars(rows, out / 'compare_metrics.png')]
    for name, pick, ylabel in (('compare_angles', lambda d: d.angles(), 'angle (rad)'),
                               ('compare_input', lambda d: d.applied, 'u (V)')):
        plt, fig, axes = _two_axis_figure(ylabel)
        for i, ax in enumerate(axes):
            if name == 'compare_angles':
                d0 = rows[0][2]
                ax.plot(d0.t, d0.reference[:, i], 'k--', lw=1, label='reference')
            for label, _, data, _ in rows:
                ax.plot(data.t, pick(data)[:, i], lw=1, label=label)
        axes[0].legend(loc='best', fontsize=8)
        files.append(_save(plt, fig, out / f'{name}.png'))
    return files
