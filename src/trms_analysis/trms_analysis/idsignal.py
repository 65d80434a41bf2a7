"""The two filters identification runs over whole records, in numpy.

:func:`first_order` is the recursion of a rotor's lag and of the cross reaction (the work
``scipy.signal.lfilter`` did for them); :func:`cubic_residuals` what is left of a signal about
a local cubic (``savgol_filter``'s smoothing). Importing ``scipy.signal`` takes most of a
second, which ``trms identify`` paid at every start for these two.
"""
from __future__ import annotations

import math

import numpy as np

# Within a block the recursion runs as a cumulative sum of the input scaled by the decay's
# inverse powers: at most this large, the sum keeps every digit a sample's own rounding would
# (relative error near 1e-14).
_POWER_SPAN = 1e2


def first_order(x: np.ndarray, decay: float) -> np.ndarray:
    """``y[n] = decay * y[n - 1] + x[n]`` from ``y[-1] = 0`` (``0 <= decay <= 1``), over
    blocks short enough that ``decay`` to the block's length stays within 1 / :data:`_POWER_SPAN`:
    each block a cumulative sum, the blocks joined by the state each passes on."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    if n == 0 or decay == 0.0:
        return x.copy()
    B = n if decay >= 1.0 else max(1, min(n, int(math.log(_POWER_SPAN) / -math.log(decay))))
    m = -(-n // B)
    X = np.zeros(m * B)
    X[:n] = x
    X = X.reshape(m, B)
    p = decay ** np.arange(B)                      # decay^j, j within a block
    local = np.cumsum(X / p, axis=1) * p           # each block from a zero state
    carry = np.zeros(m)                            # the state each block starts from
    last, d_B = 0.0, decay ** B
    ends = local[:, -1]
    for b in range(1, m):
        last = d_B * last + ends[b - 1]
        carry[b] = last
    y = local + carry[:, None] * (p * decay)[None, :]
    return y.ravel()[:n]


def cubic_residuals(y: np.ndarray, window: int) -> np.ndarray:
    """``y`` (n, k) less a cubic fitted by least squares over the ``window`` samples centred
    on each sample (odd ``window``), for the samples that have a whole window: (n - window +
    1, k)."""
    h = window // 2
    V = np.vander(np.arange(-h, h + 1, dtype=float), 4, increasing=True)
    centre = np.linalg.pinv(V)[0]                  # the fitted cubic's value at the centre
    y = np.asarray(y, dtype=float)
    win = np.lib.stride_tricks.sliding_window_view(y, window, axis=0)   # (n-w+1, k, w)
    return y[h:len(y) - h] - win @ centre
