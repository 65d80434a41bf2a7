"""What ``trms identify`` writes for a reader: ``report.md`` from the report's mapping, and a
figure per bag (its measured angles beside the identified model's free run). The fit and the
report's numbers are :mod:`trms_studies.identify`'s."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def report_markdown(rep: dict) -> str:
    """The report as Markdown."""
    lines = ['# Identification report', '',
             f'Fidelity `{rep["fidelity"]}`, start set `{rep["start"]}`; '
             + ('converged' if rep['converged'] else '**the fit did not converge: this is the '
                'best iterate**') + f' in {rep["iterations"]} iterations '
             f'({rep["model_evaluations"]} model runs, {rep.get("wall_s", 0):.1f} s).', '',
             f'Residual rms {1e3 * rep["residual_rms_rad"]:.3f} mrad against a measurement '
             f'noise of {1e3 * rep["noise_floor_rad"]:.3f} mrad'
             + ('; **the residuals exceed the noise: the model does not explain these data '
                '(a structural mismatch, or a parameter held at a wrong value)**.'
                if rep['structural_mismatch'] else '.'), '',
             '## Parameters', '',
             '| parameter | identified as | start | estimate | 95 % interval |',
             '| --- | --- | --- | --- | --- |']
    for n, p in rep['parameters'].items():
        if p['identifiable']:
            lo, hi = p['ci95']
            lines.append(f'| {n} | {p["combination"]} | {p["start"]:.6g} | '
                         f'{p["estimate"]:.6g} | [{lo:.6g}, {hi:.6g}] |')
    loose = [(n, p) for n, p in rep['parameters'].items() if p.get('loosely')]
    if loose:
        lines += ['', 'Estimated loosely (in the set, but the data do not pin them to 1 %):', '',
                  '| parameter | identified as | start | estimate | 95 % interval |',
                  '| --- | --- | --- | --- | --- |']
        lines += [f'| {n} | {p["combination"]} | {p["start"]:.6g} | {p["estimate"]:.6g} | '
                  f'[{p["ci95"][0]:.6g}, {p["ci95"][1]:.6g}] |' for n, p in loose]
    lines += ['', 'Held at the start value (the data cannot tell them):', '']
    lines += [f'- {n} = {p["estimate"]:.6g}: {p["held_because"]}'
              for n, p in rep['parameters'].items() if 'held_because' in p]
    lines += ['', 'An identified combination is the product named: its value is what the data '
              'fix; the parameter\'s estimate is that product with the held parameters at '
              'their start values (so the set reproduces the angles as it stands).', '',
              '## Fit (free run from the bag\'s first state, NRMSE %)', '',
              '| bag | use | pitch | yaw | residuals white (pitch / yaw) |',
              '| --- | --- | --- | --- | --- |']

    def pct(v):
        return 'locked' if v is None else f'{v:.2f}'

    for use, key in (('fit', 'fit_pct'), ('validation', 'validation_fit_pct')):
        for bag, f in rep[key].items():
            w = rep['whiteness'].get(bag, {})
            white = ' / '.join(('yes' if w[a]['white'] else
                                f'no ({w[a]["max_autocorrelation"]:.2f})') if a in w else '-'
                               for a in ('pitch', 'yaw')) if w else ''
            lines.append(f'| {bag} | {use} | {pct(f["pitch"])} | {pct(f["yaw"])} | {white} |')
    lines += ['', 'Figures: `fit_<bag>.png` (measured and simulated angles).', '']
    return '\n'.join(lines)


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = 1500) -> tuple:
    """The points of the line (``t``, ``y``) that draw it alike at a figure's width: in each of
    ``buckets`` runs of consecutive samples, its lowest and its highest, in time order (a
    3-minute record at 1 kHz is 180 000 points for some 700 pixels)."""
    n = len(y)
    if n <= 2 * buckets:
        return t, y
    size = n // buckets
    m = size * buckets
    blocks = y[:m].reshape(buckets, size)
    first = np.arange(buckets) * size
    idx = np.unique(np.concatenate([first + blocks.argmin(axis=1),
                                    first + blocks.argmax(axis=1), np.arange(m, n)]))
    return t[idx], y[idx]


def figures(curves: dict, out: Path) -> list:
    """One figure per record: its measured angles and the identified model's free run. Drawn
    with matplotlib's object interface (no pyplot, no global state) and the legend placed,
    not searched for (``loc='best'`` scans every point of every line)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    files = []
    for bag, c in curves.items():
        fig = Figure(figsize=(8, 5))
        FigureCanvasAgg(fig)
        axes = fig.subplots(2, 1, sharex=True)
        fig.subplots_adjust(left=0.1, right=0.97, top=0.93, bottom=0.1, hspace=0.12)
        t, y, yhat = np.asarray(c['t']), np.asarray(c['y']), np.asarray(c['yhat'])
        for i, (ax, name) in enumerate(zip(axes, ('pitch', 'yaw'))):
            ax.plot(*envelope(t, y[:, i]), label='measured', lw=1)
            if i in c['free']:
                ax.plot(*envelope(t, yhat[:, i]), '--', label='identified model (free run)',
                        lw=1)
            ax.set_ylabel(f'{name} (rad)')
            ax.grid(True, alpha=0.3)
        axes[0].legend(loc='upper right', fontsize=8)
        axes[0].set_title(bag)
        axes[1].set_xlabel('t (s)')
        f = out / f'fit_{bag}.png'
        fig.savefig(f, dpi=90)
        files.append(f)
    return files
