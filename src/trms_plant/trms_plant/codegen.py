"""The model's executable forms, generated from its one definition (no ROS import).

:mod:`trms_plant.dynamics`' functions are evaluated on symbols (:class:`Sym`): each operation
Python performs on them is recorded, in Python's order, as one statement. A Python ``if`` in
the definition picks a variant of the model; every variant (:func:`variants`) gives a
straight-line function of its own. Two renderings of the same statements:

- Python (:func:`python_rhs`, :func:`python_terms`): the forms ``trms_plant.model.make_rhs``
  and ``trms_plant.linearization.make_output_derivatives`` return, compiled once per variant
  and bound to a parameter set's constants; with numpy's functions and arrays of parameters
  the same code steps a batch of runs.
- C (``_dynamics.h``, included by ``_kernels.c``): the compiled kernels' terms, built with
  ``-ffp-contract=off`` and without fast-math, so they compute what the Python does, bit for
  bit; ``sin`` and ``cos`` check their argument as ``math.sin`` does (an infinite one is a
  ``ValueError``), and the kernels pick their variant once, when they bind the constants.

``python -m trms_plant.codegen`` writes the header beside this module; ``--check`` exits 1 when
the file differs from what it would write (a test runs that).
"""
from __future__ import annotations

import argparse
import functools
import itertools
import sys
from pathlib import Path
from types import SimpleNamespace

from . import dynamics

HEADER = Path(__file__).with_name('_dynamics.h')
LANES_HEADER = Path(__file__).with_name('_lanes.h')
CALLS = ('sin', 'cos', 'tanh', 'abs')


# -- tracing -----------------------------------------------------------------------------------
class Tracer:
    """The statements of one traced function, in the order they were performed: each
    ``(name, op, operands)``, an operand a symbol's name or a Python float."""

    def __init__(self):
        self.ops = []

    def emit(self, op: str, *operands) -> 'Sym':
        """Record one operation on its operands; the symbol of its result."""
        name = f't{len(self.ops)}'
        self.ops.append((name, op, tuple(_operand(v) for v in operands)))
        return Sym(self, name)


def _operand(v):
    if isinstance(v, Sym):
        return v.name
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TypeError(f'cannot trace {v!r}')
    return float(v)


class Sym:
    """A double of the traced function: arithmetic on it records the operation."""

    __slots__ = ('tracer', 'name')

    def __init__(self, tracer: Tracer, name: str):
        self.tracer, self.name = tracer, name

    def __add__(self, o): return self.tracer.emit('+', self, o)         # noqa: E704
    def __radd__(self, o): return self.tracer.emit('+', o, self)        # noqa: E704
    def __sub__(self, o): return self.tracer.emit('-', self, o)         # noqa: E704
    def __rsub__(self, o): return self.tracer.emit('-', o, self)        # noqa: E704
    def __mul__(self, o): return self.tracer.emit('*', self, o)         # noqa: E704
    def __rmul__(self, o): return self.tracer.emit('*', o, self)        # noqa: E704
    def __truediv__(self, o): return self.tracer.emit('/', self, o)     # noqa: E704
    def __rtruediv__(self, o): return self.tracer.emit('/', o, self)    # noqa: E704
    def __neg__(self): return self.tracer.emit('neg', self)             # noqa: E704

    def __bool__(self):
        raise TypeError('a traced value decides nothing: the definition may branch on the '
                        'model variant only')


def _functions(tracer: Tracer) -> SimpleNamespace:
    """The elementary functions on symbols."""
    calls = {n: functools.partial(tracer.emit, n) for n in CALLS}
    return SimpleNamespace(**calls, floor_at=functools.partial(tracer.emit, 'floor_at'))


def variants(flags: tuple) -> list:
    """Every combination of the variant flags, as dicts, in the order of their index (flag i
    is bit i)."""
    return [dict(zip(flags, bits[::-1]))
            for bits in itertools.product((False, True), repeat=len(flags))]


def index_expr(flags: tuple, field: str = 'k') -> str:
    """The C expression of a variant's index from the struct's flag fields."""
    return ' | '.join(f'({field}->{n} ? {1 << i} : 0)' for i, n in enumerate(flags))


@functools.lru_cache(maxsize=None)
def trace(kind: str, flags: tuple) -> tuple:
    """(statements, results) of ``kind`` (``'rhs'`` or ``'terms'``) in the variant ``flags``
    ((name, value) pairs): only the statements a result depends on, in order."""
    fn, constants, args, outputs = {
        'rhs': (dynamics.rhs, dynamics.RHS_CONSTANTS,
                [[f'x{i}' for i in range(7)], 'u1', 'u2', [f'd{i}' for i in range(4)]], 7),
        'terms': (dynamics.output_terms, dynamics.TERMS_CONSTANTS,
                  [[f'x{i}' for i in range(7)]], len(dynamics.TERMS)),
    }[kind]
    tr = Tracer()
    k = SimpleNamespace(**{n: Sym(tr, f'k.{n}') for n in constants}, **dict(flags))
    out = fn(_functions(tr), k, *[_bind(tr, a) for a in args])
    assert len(out) == outputs
    results = tuple(_operand(v) for v in out)
    return _live(tr.ops, results), results


def _bind(tr: Tracer, arg):
    """Symbols for a traced function's argument: a name, or a sequence of names."""
    if isinstance(arg, (list, tuple)):
        return tuple(Sym(tr, a) for a in arg)
    return Sym(tr, arg)


def _live(ops: list, results: tuple) -> tuple:
    """The statements the results depend on (a value a variant computes and never uses, a
    thrust on a locked axis, goes)."""
    used, keep = {r for r in results if isinstance(r, str)}, []
    for name, op, operands in reversed(ops):
        if name in used:
            used.update(v for v in operands if isinstance(v, str))
            keep.append((name, op, operands))
    return tuple(keep[::-1])


# -- Python ------------------------------------------------------------------------------------
def _py(v) -> str:
    return v[2:] if isinstance(v, str) and v.startswith('k.') else (
        v if isinstance(v, str) else repr(v))


def _py_statement(name: str, op: str, a) -> str:
    if op == 'neg':
        return f'{name} = -{_py(a[0])}'
    if op in CALLS:
        return f'{name} = {op}({_py(a[0])})'
    if op == 'floor_at':
        return f'{name} = floor_at({_py(a[0])}, {_py(a[1])})'
    return f'{name} = {_py(a[0])} {op} {_py(a[1])}'


@functools.lru_cache(maxsize=None)
def python_source(kind: str, flags: tuple, outputs: int | None = None) -> str:
    """The Python function of ``kind`` in the variant ``flags``: ``rhs(x, u1, u2, d)`` or
    ``terms(x)``, the first ``outputs`` results (all by default), its constants and functions
    globals of the namespace it is bound in."""
    ops, results = trace(kind, flags)
    results = results[:outputs]
    head = ['def rhs(x, u1, u2, d):', '    x0, x1, x2, x3, x4, x5, x6 = x',
            '    d0, d1, d2, d3 = d'] if kind == 'rhs' else [
        'def terms(x):', '    x0, x1, x2, x3, x4, x5, x6 = x']
    body = ['    ' + _py_statement(*s) for s in ops]
    return '\n'.join(head + body + [f'    return ({", ".join(_py(r) for r in results)},)'])


@functools.lru_cache(maxsize=None)
def _code(kind: str, flags: tuple, outputs: int | None):
    return compile(python_source(kind, flags, outputs), f'<trms_plant.codegen {kind}>', 'exec')


def _bound(kind: str, constants: dict, names: tuple, flag_names: tuple, f,
           outputs: int | None = None):
    flags = tuple((n, bool(constants[n])) for n in flag_names)
    ns = {n: constants[n] for n in names}
    ns.update(sin=f.sin, cos=f.cos, tanh=f.tanh, abs=f.abs, floor_at=f.floor_at)
    exec(_code(kind, flags, outputs), ns)
    return ns['rhs' if kind == 'rhs' else 'terms']


def python_rhs(constants: dict, f):
    """``rhs(x, u1, u2, d) -> dx``: :func:`trms_plant.dynamics.rhs` for the constants of
    :func:`~trms_plant.dynamics.rhs_constants` (their variant flags pick the function) with
    the elementary functions ``f`` (math's, or numpy's for a batch)."""
    return _bound('rhs', constants, dynamics.RHS_CONSTANTS, dynamics.RHS_FLAGS, f)


def python_terms(constants: dict, f, partials: bool = True):
    """``terms(x)``: :func:`trms_plant.dynamics.output_terms` for the constants of
    :func:`~trms_plant.dynamics.terms_constants`, all of :data:`~trms_plant.dynamics.TERMS`
    with ``partials``, else the first seven."""
    return _bound('terms', constants, dynamics.TERMS_CONSTANTS, dynamics.TERMS_FLAGS, f,
                  None if partials else 7)


# -- C -----------------------------------------------------------------------------------------
def _c(v) -> str:
    if isinstance(v, float):
        return repr(v)
    if v.startswith('k.'):
        return f'k->{v[2:]}'
    if v[0] in 'xd' and v[1:].isdigit():
        return f'{v[0]}[{v[1:]}]'
    return v


def _statements(name: str, op: str, a, operand, guard) -> list:
    """One traced operation as C statements: ``operand`` renders an operand, ``guard(arg)``
    is the statement before a sin or cos of ``arg`` (its infinite argument's check)."""
    x = [operand(v) for v in a]
    if op == 'neg':
        return [f'const double {name} = -{x[0]};']
    if op in ('sin', 'cos'):
        return [guard(x[0]), f'const double {name} = {op}({x[0]});']
    if op in CALLS:
        return [f'const double {name} = {"fabs" if op == "abs" else op}({x[0]});']
    if op == 'floor_at':
        return [f'const double {name} = ({x[0]} < {x[1]} ? {x[1]} : {x[0]});']
    return [f'const double {name} = {x[0]} {op} {x[1]};']


def _c_statements(name: str, op: str, a) -> list:
    return _statements(name, op, a, _c, lambda arg: f'if (isinf({arg})) return -1;')


def _c_function(name: str, signature: str, kind: str, flags: dict, out: str) -> list:
    ops, results = trace(kind, tuple(flags.items()))
    body = ['    ' + ln for s in ops for ln in _c_statements(*s)]
    body += [f'    {out}[{i}] = {_c(v)};' for i, v in enumerate(results)]
    return ([f'/* {kind}, {", ".join(f"{n} {int(v)}" for n, v in flags.items())} */',
             f'static int {name}({signature})', '{'] + body + ['    return 0;', '}', ''])


def generate() -> str:
    """The text of ``_dynamics.h``."""
    lines = ['/* GENERATED by trms_plant.codegen from trms_plant/dynamics.py: do not edit.',
             ' * python -m trms_plant.codegen writes it again. Each function is one variant',
             ' * of the definition, every operation in the order Python performs it; 0, or -1',
             ' * for an infinite argument of sin or cos (math.sin\'s ValueError). */', '']
    for kind, struct, sig_rest, out, flags, macro in (
            ('rhs', 'Rk4', 'const double *x, double u1, double u2, const double *d, double *dx',
             'dx', dynamics.RHS_FLAGS, 'RHS'),
            ('terms', 'Terms', 'const double *x, double *out', 'out', dynamics.TERMS_FLAGS,
             'TERMS')):
        sig = f'const {struct} *k, {sig_rest}'
        names = []
        for i, v in enumerate(variants(flags)):
            names.append(f'{kind}_{i}')
            lines += _c_function(names[-1], sig, kind, v, out)
        fn_type = 'RhsFn' if kind == 'rhs' else 'TermsFn'
        lines += [f'typedef int (*{fn_type})({sig});',
                  f'static const {fn_type} {macro}[{len(names)}] = {{{", ".join(names)}}};',
                  f'#define {macro}_INDEX(k) ({index_expr(flags)})', '']
    return '\n'.join(lines)


# -- C over lanes ------------------------------------------------------------------------------
def _lane(v) -> str:
    if isinstance(v, float):
        return repr(v)
    if v.startswith('k.'):
        return f'k[{dynamics.RHS_CONSTANTS.index(v[2:])} * LANES + b]'
    if v[0] == 'x' and v[1:].isdigit():
        return f'x[{v[1:]} * LANES + b]'
    if v[0] == 'd' and v[1:].isdigit():
        return '0.0'                    # a batch of runs has no disturbance
    if v in ('u1', 'u2'):
        return f'{v}[b]'
    return v


def _lane_statements(name: str, op: str, a) -> list:
    return _statements(name, op, a, _lane, lambda arg: (
        f'{{ const double w = fabs({arg}); worst = w > worst ? w : worst; }}'))


def _lane_function(name: str, flags: dict) -> list:
    ops, results = trace('rhs', tuple(flags.items()))
    body = ['        ' + ln for s in ops for ln in _lane_statements(*s)]
    body += [f'        dx[{i} * LANES + b] = {_lane(v)};' for i, v in enumerate(results)]
    return ([f'/* rhs over lanes, {", ".join(f"{n} {int(v)}" for n, v in flags.items())} */',
             f'LANES_TARGETS static void {name}(const double *restrict k, '
             'const double *restrict x, const double *restrict u1, '
             'const double *restrict u2, double *restrict dx, double *restrict big)', '{',
             '    LANES_ALIGNED(k); LANES_ALIGNED(x); LANES_ALIGNED(u1); LANES_ALIGNED(u2);',
             '    LANES_ALIGNED(dx); LANES_ALIGNED(big);',
             '    for (int b = 0; b < LANES; b++) {',
             '        double worst = big[b];'] + body
            + ['        big[b] = worst;', '    }', '}', ''])


def generate_lanes() -> str:
    """The text of ``_lanes.h``: the rhs of every variant over LANES independent runs at once
    (``_batch.c``), each statement a loop over the runs the compiler vectorizes."""
    lines = ['/* GENERATED by trms_plant.codegen from trms_plant/dynamics.py: do not edit.',
             ' * python -m trms_plant.codegen writes it again. Each function is one variant of',
             ' * the rhs over LANES runs: k the constants (RHS_CONSTANTS\' order, LANES each), x',
             ' * the 7 states and dx their derivatives (LANES each), u1 and u2 the voltages, no',
             ' * disturbance; big[b] the largest |argument| of sin and cos so far (an infinite',
             ' * one is math.sin\'s ValueError). */', '']
    names = []
    for i, v in enumerate(variants(dynamics.RHS_FLAGS)):
        names.append(f'rhs_lanes_{i}')
        lines += _lane_function(names[-1], v)
    lines += ['typedef void (*RhsLanesFn)(const double *restrict, const double *restrict, '
              'const double *restrict, const double *restrict, double *restrict, '
              'double *restrict);',
              f'static const RhsLanesFn RHS_LANES[{len(names)}] = {{{", ".join(names)}}};', '']
    return '\n'.join(lines)


GENERATED = ((HEADER, generate), (LANES_HEADER, generate_lanes))


def main(argv=None) -> int:
    """``python -m trms_plant.codegen [--check]``: write the headers, or exit 1 if one is
    stale."""
    ap = argparse.ArgumentParser(
        description='Write (or check) trms_plant/_dynamics.h and _lanes.h.')
    ap.add_argument('--check', action='store_true',
                    help='exit 1 if the header differs from what would be written')
    args = ap.parse_args(argv)
    stale = 0
    for path, make in GENERATED:
        text = make()
        if not args.check:
            path.write_text(text)
        elif (path.read_text() if path.is_file() else '') != text:
            print(f'{path}: stale; python -m trms_plant.codegen writes it', file=sys.stderr)
            stale = 1
    return stale


if __name__ == '__main__':
    raise SystemExit(main())
