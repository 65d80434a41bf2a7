"""Per-axis metrics of a run from plain arrays, and their text table.

The same function serves the in-process engine, a graph run's observer and a recorded bag:
whatever produced the arrays, the numbers are computed one way.
"""
from __future__ import annotations

import math

import numpy as np

from . import metrics as M

AXES = ('pitch', 'yaw')
KEYS = ('ISE', 'IAE', 'ITSE', 'ITAE', 'e_rms', 'e_max', 'settling_time', 'rise_time',
        'overshoot_pct', 'steady_state_error', 'u_energy', 'u_norm', 'u_mean_abs',
        'chattering_tv', 'chattering_hf', 'saturation_fraction')


def _step_like(t, yd) -> tuple | None:
    """(t0, y0, y_final) when the reference goes from one level to another and stays there.
    Samples without a reference (NaN) are left out."""
    ok = np.isfinite(yd)
    if ok.sum() < 2:
        return None
    t, yd = t[ok], yd[ok]
    span = float(np.max(yd) - np.min(yd))
    if span <= 1e-9:
        return None
    tail = t >= t[0] + 0.8 * (t[-1] - t[0])
    if np.ptp(yd[tail]) > 1e-2 * span:
        return None
    y0, yf = float(yd[0]), float(yd[-1])
    if abs(yf - y0) < 0.5 * span:
        return None
    moved = np.flatnonzero(np.abs(yd - y0) > 1e-9 * max(1.0, abs(yf - y0)))
    return (float(t[moved[0]]), y0, yf) if moved.size else None


def _constant(yd) -> bool:
    ok = np.isfinite(yd)
    return ok.sum() >= 2 and float(np.ptp(yd[ok])) <= 1e-9


def _regulation(t, y, yd) -> tuple | None:
    """(t0, y0, y_final) for a reference that holds one value from the first sample (a step
    at t = 0, or regulation from an initial offset): a step from the output's initial value
    to the reference, as MATLAB's ``stepinfo`` takes it; None if the output starts there."""
    ok = np.isfinite(yd) & np.isfinite(y)
    if not ok.any():
        return None
    first = np.flatnonzero(ok)[0]
    y0, yf = float(y[first]), float(yd[ok][0])
    return (float(t[first]), y0, yf) if abs(yf - y0) > 1e-9 * max(1.0, abs(yf)) else None


def axis_metrics(t, y, yd, u, u_max: float = 2.5, band: float = 0.02) -> dict:
    """Metrics of one axis: output y, reference yd, input u, all sampled at t (s).

    Step-like references (one level to another, flat to 1 % of the step over the last 20 % of
    the window) get the classical step figures (settling to ``band`` of the step, 10-90 %
    rise, overshoot) from the reference's first movement. A constant reference is a step from
    the output's initial value to it, at the first sample (none if the output starts there:
    NaN). Otherwise settling_time is the first time after which |e| <= band * span(yd) for
    good, and rise time and overshoot are NaN.
    """
    t, y, yd, u = (np.asarray(a, dtype=float) for a in (t, y, yd, u))
    e = y - yd
    out = {'ISE': M.ise(t, e), 'IAE': M.iae(t, e), 'ITSE': M.itse(t, e), 'ITAE': M.itae(t, e),
           'e_rms': M.e_rms(t, e), 'e_max': M.e_max(e),
           'steady_state_error': M.steady_state_error(t, e),
           'u_energy': M.u_energy(t, u), 'u_norm': float(np.sqrt(M.u_energy(t, u))),
           'u_mean_abs': M.u_mean_abs(t, u), 'chattering_tv': M.chattering_tv(t, u),
           'chattering_hf': M.chattering_hf(t, u),
           'saturation_fraction': M.saturation_fraction(u, u_max)}
    constant = _constant(yd)
    step = _regulation(t, y, yd) if constant else _step_like(t, yd)
    if step is not None:
        out.update(M.step_metrics(t, y, step[0], step[1], step[2], band=band))
    elif constant:                          # regulation with no offset to remove: no step
        out.update({'settling_time': math.nan, 'rise_time': math.nan,
                    'overshoot_pct': math.nan})
    else:
        span = float(np.ptp(yd)) if yd.size else 0.0
        outside = np.abs(e) > band * span if span > 0 else np.abs(e) > 0
        if not outside.any():
            settling = 0.0
        elif outside[-1]:
            settling = math.nan
        else:
            settling = float(t[np.flatnonzero(outside)[-1] + 1] - t[0])
        out.update({'settling_time': settling, 'rise_time': math.nan,
                    'overshoot_pct': math.nan})
    return {k: out[k] for k in KEYS}


def run_metrics(t, angles, reference, u, u_max: float = 2.5) -> dict:
    """Both axes: ``angles`` (n, 2), ``reference`` (n, 2) y_d, ``u`` (n, 2)."""
    return {a: axis_metrics(t, angles[:, i], reference[:, i], u[:, i], u_max)
            for i, a in enumerate(AXES)}


def format_table(metrics: dict, title: str = '') -> str:
    """Metrics side by side per axis, as a text table."""
    cols = list(metrics)
    lines = [title] if title else []
    lines.append(f'{"metric":<22}' + ''.join(f'{c:>14}' for c in cols))
    for k in KEYS:
        row = f'{k:<22}'
        for c in cols:
            v = metrics[c].get(k, math.nan)
            row += f'{v:>14.4g}' if isinstance(v, float) else f'{str(v):>14}'
        lines.append(row)
    return '\n'.join(lines)
