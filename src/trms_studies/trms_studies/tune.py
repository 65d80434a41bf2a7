"""``trms tune``: a law's gains searched to minimise an objective over a Monte Carlo set, on
the batch engine (robust tuning: every candidate meets the same perturbed plants, not one
nominal run).

- Search space: ``config/tuning.yaml``, per law and axis each gain's [low, high] (``log``:
  searched on its logarithm); the gains it does not list keep the gain file's values.
- Objective: an expression over the metrics of :mod:`trms_analysis.report` (``ITAE``,
  ``chattering_tv``, ``settling_time``, ...), each name the sum over both axes and
  ``pitch_<name>`` / ``yaw_<name>`` one axis, averaged over the Monte Carlo runs; a metric that
  is undefined in a run (a step that never settles) counts as :data:`UNDEFINED`.
- Constraints: the control bounds of ``trms reproduce`` (settling under 6 s, overshoot under
  5 %, steady-state error under 1 %, chattering under 20 V/s, |u| <= u_max, a disturbance
  rejected to within 2 %), as penalties averaged over the runs: each figure out of its bound
  adds ``PENALTY`` x (0.1 + its relative excess, at most 10; 1 when undefined). (|u| holds
  by construction: the controller clamps its command.)
- Search: scipy's ``differential_evolution``: derivative-free, bounded, global, already a
  dependency, and it takes a whole generation at once (``vectorized``), which the batch engine
  runs as one batch (candidates x runs). Optuna's samplers would add a dependency and propose
  one trial at a time.

The result is a gain file in ``config/controllers/<law>.yaml`` form, with the command that
made it in its header; ``trms sim --gains FILE`` (and run, montecarlo) applies it.
"""
from __future__ import annotations

import ast
import copy
import math
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from trms_analysis.report import AXES, KEYS
from trms_common.config import ConfigError, config_dir, load_yaml
from trms_control.laws import GAINS, build_axis, check_law, validate_gains

from trms_engines.engine import Engine
from trms_engines.run_config import RunConfig
from .montecarlo import (Spread, bound_keys, closed_loop_config, draws, evaluate,
                         run_metrics_of, with_law)
from .reproduce import BOUNDS, violations

DEFAULT_OBJECTIVE = 'ITAE + 0.01 * chattering_tv'
PENALTY = 10.0
UNDEFINED = 1e3
POPSIZE = 4                     # population = POPSIZE x number of searched gains


def search_space(law: str, path: Path | None = None, integral: bool = False) -> list:
    """[(axis, gain, low, high, log)] of ``law`` from ``config/tuning.yaml``; with
    ``integral``, the integral term c0 too (SMC, TSMC, STA: the surface's variant)."""
    path = path or config_dir('trms_studies') / 'tuning.yaml'
    data = load_yaml(path) or {}
    table = data.get(law)
    if not table:
        raise ConfigError(f'{path}: no search bounds for {law}')
    if integral:
        if 'c0' not in GAINS[law]:
            raise ConfigError(f'--integral: {law} has no integral variant (its surface has '
                              'one already)' if law == 'ismc' else f'--integral: not for {law}')
        table = {a: dict(table.get(a) or {}, **(data.get('integral', {}).get(a) or {}))
                 for a in AXES}
    out = []
    for axis in AXES:
        for gain, spec in (table.get(axis) or {}).items():
            if not isinstance(spec, list) or len(spec) not in (2, 3):
                raise ConfigError(f'{path}: {law}.{axis}.{gain}: expected [low, high] or '
                                  '[low, high, log]')
            low, high = float(spec[0]), float(spec[1])
            log = len(spec) == 3 and spec[2] == 'log'
            if not low < high or (log and low <= 0.0):
                raise ConfigError(f'{path}: {law}.{axis}.{gain}: bad bounds {spec}')
            out.append((axis, gain, low, high, log))
    return out


def to_gains(u, space: list, base: dict) -> dict:
    """Unit coordinates (one per searched gain, in [0, 1]) -> axis -> gain -> value."""
    gains = {a: dict(base[a]) for a in AXES}
    for v, (axis, gain, low, high, log) in zip(u, space):
        v = min(max(float(v), 0.0), 1.0)
        gains[axis][gain] = (math.exp(math.log(low) + v * (math.log(high) - math.log(low)))
                             if log else low + v * (high - low))
    return gains


def to_unit(gains: dict, space: list) -> np.ndarray:
    """The gains as a point of the unit cube of the search ``space`` (log-scaled where it says)."""
    out = []
    for axis, gain, low, high, log in space:
        g = min(max(float(gains[axis][gain]), low), high)
        out.append((math.log(g) - math.log(low)) / (math.log(high) - math.log(low)) if log
                   else (g - low) / (high - low))
    return np.array(out)


def objective(expr: str) -> Callable:
    """``expr`` compiled: f(namespace) -> float. Names: report.KEYS, their per-axis forms
    (``pitch_ITAE``), numbers, + - * / **, abs, max, min, sqrt."""
    names = set(KEYS) | {f'{a}_{k}' for a in AXES for k in KEYS}
    funcs = {'abs': abs, 'max': max, 'min': min, 'sqrt': math.sqrt}
    try:
        tree = ast.parse(expr, mode='eval')
    except SyntaxError as exc:
        raise ConfigError(f'--objective {expr!r}: {exc.msg}') from None
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and node.id not in names | set(funcs):
            raise ConfigError(f'--objective: unknown name {node.id!r}; use the metrics '
                              f'({", ".join(KEYS)}), per axis as pitch_<name> or yaw_<name>')
        if isinstance(node, (ast.Attribute, ast.Subscript, ast.Lambda)):
            raise ConfigError(f'--objective {expr!r}: only names, numbers, operators and '
                              'abs/max/min/sqrt')
    code = compile(tree, '<objective>', 'eval')
    return lambda ns: float(eval(code, {'__builtins__': {}}, dict(funcs, **ns)))


def score(items: list, f: Callable, constraints=tuple(BOUNDS)) -> tuple:
    """(objective + penalties, objective, penalty) over one candidate's runs; the bounds in
    ``constraints`` (keys of reproduce.BOUNDS) are penalised."""
    ns = {}
    for k in KEYS:
        per_axis = []
        for a in AXES:
            v = np.array([it['metrics'][a][k] for it in items], dtype=float)
            v = np.where(np.isfinite(v), v, UNDEFINED)
            ns[f'{a}_{k}'] = float(v.mean())
            per_axis.append(v)
        ns[k] = float((per_axis[0] + per_axis[1]).mean())
    value = f(ns)
    penalty = 0.0
    for it in items:
        for _, key, v in violations(it['bounds'] or {}, constraints):
            excess = min(v / BOUNDS[key] - 1.0, 10.0) if math.isfinite(v) else 1.0
            penalty += PENALTY * (0.1 + excess)
    penalty /= len(items)
    total = value + penalty if math.isfinite(value) else math.inf
    return total, value, penalty


def _valid(law: str, gains: dict) -> bool:
    try:
        for a in AXES:
            build_axis(law, validate_gains(law, gains[a], f'{law}.{a}'))
    except ConfigError:
        return False
    return True


def gain_file_text(law: str, gains: dict, header: list) -> str:
    """A gain file for ``law`` (``config/controllers`` form), ``header`` as its comment."""
    body = {'/trms/controller': {'ros__parameters': {law: {
        a: {g: float(f'{v:.6g}') for g, v in gains[a].items()} for a in AXES}}}}
    return ''.join(f'# {line}\n' for line in header) + yaml.safe_dump(body, sort_keys=False)


def tune(base: dict, law: str, expr: str = DEFAULT_OBJECTIVE, budget: int = 200,
         runs: int = 8, spread: Spread = Spread(), seed: int = 0, batch: int = 500,
         workers: int = 1, scheduler: str | None = None,
         progress: Callable | None = None, command: str = '', integral: bool = False,
         constraints: tuple = tuple(BOUNDS)) -> dict:
    """Search ``law``'s gains around the closed-loop scenario document ``base`` (its gains for
    ``law`` the start); returns the best gains, the search's record and the scores of the
    starting and the best gains."""
    from scipy.optimize import differential_evolution
    law = check_law(law)
    f = objective(expr)
    constraints = bound_keys(constraints, '--constraints')
    base = with_law(base, law)
    config = closed_loop_config(base)
    mc = draws(base, runs, spread, seed)
    start = {a: validate_gains(law, g, f'{law}.{a}')
             for a, g in config.controller.gains[law].items()}
    space = search_space(law, integral=integral)
    history = []

    def evaluate_gains(cands: list) -> list:
        valid = [_valid(law, c) for c in cands]
        maps = []
        for g in (c for c, ok in zip(cands, valid) if ok):
            for m in mc:
                d = copy.deepcopy(m)
                d['controller']['gains'] = {law: g}
                maps.append(d)
        items = iter(evaluate(maps, batch, workers, envelope=False, scheduler=scheduler))
        return [score([next(items) for _ in range(runs)], f, constraints) if ok
                else (math.inf, math.inf, math.inf) for ok in valid]

    budget = max(int(budget), 2 * POPSIZE * len(space))
    pop = POPSIZE * len(space)
    generations = max(1, budget // pop - 1)

    def fun(U):
        cands = [to_gains(U[:, j], space, start) for j in range(U.shape[1])]
        scores = evaluate_gains(cands)
        history.extend(s[0] for s in scores)
        if progress:
            progress(len(history), pop * (generations + 1))
        return np.array([min(s[0], 1e12) for s in scores])

    res = differential_evolution(fun, [(0.0, 1.0)] * len(space), popsize=POPSIZE,
                                 maxiter=generations, seed=seed, polish=False, tol=0.0,
                                 vectorized=True, updating='deferred',
                                 x0=to_unit(start, space))
    best = to_gains(res.x, space, start)
    # (apart: with --integral the start may have no integral term, and a batch's runs agree)
    before, after = evaluate_gains([start])[0], evaluate_gains([best])[0]
    nominal = {}
    for name, g in (('before', start), ('after', best)):
        d = copy.deepcopy(base)
        d['controller'] = dict(d['controller'], law=law, gains={law: g})
        one = RunConfig.from_mapping(d)
        nominal[name] = run_metrics_of(one, Engine(one).run())
    return {'law': law, 'scenario': config.name, 'objective': expr, 'runs': runs,
            'constraints': list(constraints),
            'evaluations': len(history), 'generations': generations, 'space': space,
            'start': start, 'best': best, 'score_before': before, 'score_after': after,
            'nominal': nominal, 'command': command}
