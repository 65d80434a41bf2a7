"""Arithmetic that is the same for one run and for a batch of runs.

The model, the laws and the estimators are written once, over Python floats. The batch engine
(:mod:`trms_engines.batch`) runs the very same code with numpy arrays of shape (N,) in place of
the floats: N runs advanced together. Arithmetic and ``abs`` already work on both; what does
not is control flow on a value (``if v > 0``), so the few decisions on a *value* in those cores
go through the functions below. Each takes the scalar path (a conditional expression, as cheap
as writing it inline less one call) unless an argument is an array, and then the elementwise
numpy form, which gives the same float as the scalar path for every element.

Decisions on *configuration* (a fidelity, a law, a gain of 0) stay plain ``if``: a batch shares
its configuration.
"""
from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np

_ndarray = np.ndarray


def is_array(v) -> bool:
    """Whether ``v`` is a numpy array (a batch) rather than a float (one run)."""
    return v.__class__ is _ndarray


def select(cond, a, b):
    """``a if cond else b``, elementwise when ``cond`` is an array."""
    if cond.__class__ is _ndarray:
        return np.where(cond, a, b)
    return a if cond else b


def clamp(v, limit: float):
    """``v`` clamped to [-limit, limit] (``limit`` a float)."""
    if v.__class__ is _ndarray:
        # (np.clip gives the same and costs three times more on a few hundred elements)
        return np.minimum(np.maximum(v, -limit), limit)
    return limit if v > limit else -limit if v < -limit else v


def finite_clamp(v, limit: float):
    """``v`` clamped to [-limit, limit]; 0 where ``v`` is NaN or infinite."""
    if v.__class__ is _ndarray:
        return np.where(np.isfinite(v), np.minimum(np.maximum(v, -limit), limit), 0.0)
    # v - v is 0 for a finite v only
    return (limit if v > limit else -limit if v < -limit else v) if v - v == 0.0 else 0.0


def floor_at(v, low):
    """max(v, low), with ``low`` returned where v < low."""
    if v.__class__ is _ndarray or low.__class__ is _ndarray:
        return np.where(v < low, low, v)
    return low if v < low else v


def ceil_at(v, high):
    """min(v, high), with ``high`` returned where v > high."""
    if v.__class__ is _ndarray or high.__class__ is _ndarray:
        return np.where(v > high, high, v)
    return high if v > high else v


def sgn(v):
    """The sign: 1.0, -1.0 or 0.0."""
    if v.__class__ is _ndarray:
        return np.sign(v)
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


def copysign(a, b):
    """``a`` with the sign of ``b``, elementwise for arrays."""
    if a.__class__ is _ndarray or b.__class__ is _ndarray:
        return np.copysign(a, b)
    return math.copysign(a, b)


def sqrt(v):
    """The square root, numpy's for an array, math's for a float."""
    return np.sqrt(v) if v.__class__ is _ndarray else math.sqrt(v)


def anything(cond) -> bool:
    """Whether ``cond`` holds (for one element at least)."""
    return bool(cond.any()) if cond.__class__ is _ndarray else bool(cond)


class Functions(NamedTuple):
    """The elementary functions of one library (math's or numpy's), and the two the model
    decides with (``abs``, :func:`floor_at`, which serve floats and arrays alike)."""

    sin: Callable
    cos: Callable
    tanh: Callable
    exp: Callable
    abs: Callable
    floor_at: Callable


_MATH = Functions(math.sin, math.cos, math.tanh, math.exp, abs, floor_at)
_NUMPY = Functions(np.sin, np.cos, np.tanh, np.exp, abs, floor_at)


def functions(value) -> Functions:
    """numpy's elementary functions if ``value`` (a parameter) is an array, else math's: for
    closures that bind them once (a model specialised for a parameter set; a batch's
    parameters are all arrays, one run's all floats)."""
    return _NUMPY if value.__class__ is _ndarray else _MATH
