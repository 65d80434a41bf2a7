"""Tracking and control-effort metrics as plain numpy functions (docs/recording.md).

Every function takes time ``t`` (s, 1-D, increasing) and a signal sampled at those instants.
Integrals use the left-rectangle rule over the sample intervals, which is what a zero-order-hold
loop actually applies; for smooth signals at 1 kHz the difference to the trapezoid is O(dt).
"""
from __future__ import annotations

import numpy as np


def _dt(t: np.ndarray) -> np.ndarray:
    d = np.diff(t)
    return np.append(d, d[-1] if d.size else 0.0)


def ise(t, e) -> float:
    """Integral of e^2 (rad^2 s)."""
    return float(np.sum(np.asarray(e) ** 2 * _dt(t)))


def iae(t, e) -> float:
    """Integral of |e| (rad s)."""
    return float(np.sum(np.abs(e) * _dt(t)))


def itse(t, e) -> float:
    """Integral of (t - t0) e^2."""
    t = np.asarray(t)
    return float(np.sum((t - t[0]) * np.asarray(e) ** 2 * _dt(t)))


def itae(t, e) -> float:
    """Integral of (t - t0) |e|."""
    t = np.asarray(t)
    return float(np.sum((t - t[0]) * np.abs(e) * _dt(t)))


def e_rms(t, e) -> float:
    """Root-mean-square error over the run (the unit of e)."""
    return float(np.sqrt(ise(t, e) / max(t[-1] - t[0] + _dt(t)[-1], 1e-300)))


def e_max(e) -> float:
    """Largest |e| (the unit of e)."""
    return float(np.max(np.abs(e)))


def u_energy(t, u) -> float:
    """Integral of u^2 (V^2 s)."""
    return ise(t, u)


def u_mean_abs(t, u) -> float:
    """Time-averaged |u| (V)."""
    return float(iae(t, u) / max(t[-1] - t[0] + _dt(t)[-1], 1e-300))


def chattering_tv(t, u) -> float:
    """Total variation of u per second (V/s): sum |u[k+1] - u[k]| over the duration."""
    u = np.asarray(u)
    span = t[-1] - t[0]
    return float(np.sum(np.abs(np.diff(u))) / span) if span > 0 else 0.0


def chattering_hf(t, u, cutoff_hz: float = 20.0) -> float:
    """Share of the (mean-removed) energy of u above ``cutoff_hz``, in [0, 1]."""
    u = np.asarray(u, dtype=float) - np.mean(u)
    if u.size < 4:
        return 0.0
    spec = np.abs(np.fft.rfft(u)) ** 2
    f = np.fft.rfftfreq(u.size, float(np.median(np.diff(t))))
    total = spec.sum()
    return float(spec[f > cutoff_hz].sum() / total) if total > 0 else 0.0


def saturation_fraction(u, u_max: float, tol: float = 1e-9) -> float:
    """Share of samples with |u| at the clamp ``u_max`` (V), in [0, 1]."""
    return float(np.mean(np.abs(u) >= u_max - tol))


def step_metrics(t, y, t0: float, y0: float, y_final: float, band: float = 0.02) -> dict:
    """Settling time (band of the step size), rise time (10-90 %), overshoot (%) of a step.

    Times are measured from the step instant ``t0``. ``settling_time`` is the first time after
    which y stays within ``band * |y_final - y0|`` of y_final until the end (NaN if never).
    """
    t, y = np.asarray(t), np.asarray(y)
    amp = y_final - y0
    after = t >= t0
    ta, ya = t[after], y[after]
    if abs(amp) == 0.0 or ta.size == 0:
        return {'settling_time': float('nan'), 'rise_time': float('nan'),
                'overshoot_pct': float('nan')}
    sign = np.sign(amp)
    norm = (ya - y0) / amp                      # 0 at start, 1 at the target
    outside = np.abs(ya - y_final) > band * abs(amp)
    if not outside.any():
        settling = 0.0
    elif outside[-1]:
        settling = float('nan')
    else:
        last = np.flatnonzero(outside)[-1]
        settling = float(ta[last + 1] - t0)
    i10 = np.flatnonzero(norm >= 0.1)
    i90 = np.flatnonzero(norm >= 0.9)
    rise = float(ta[i90[0]] - ta[i10[0]]) if i10.size and i90.size else float('nan')
    overshoot = float(max(0.0, np.max(sign * (ya - y_final)) / abs(amp) * 100.0))
    return {'settling_time': settling, 'rise_time': rise, 'overshoot_pct': overshoot}


def steady_state_error(t, e, tail: float = 1.0) -> float:
    """Mean |e| over the last ``tail`` seconds."""
    t = np.asarray(t)
    m = t >= t[-1] - tail
    return float(np.mean(np.abs(np.asarray(e)[m])))
