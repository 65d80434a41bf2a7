"""C from the model's one definition: ``_dynamics.h`` for ``_kernels.c`` (no ROS import).

:mod:`trms_plant.dynamics`' functions are evaluated on symbols (:class:`Sym`): each operation
Python performs on them becomes one C statement, in Python's order, so the compiled kernels
(built with ``-ffp-contract=off``, without fast-math) compute what the Python does, bit for
bit. A Python ``if`` in the definition picks a variant of the model; every variant
(:func:`variants`) becomes a C function of its own, and the kernels pick theirs once, when they
bind the constants. ``sin`` and ``cos`` of a symbol check the argument as ``math.sin`` does (an
infinite one is a ``ValueError``).

``python -m trms_plant.codegen`` writes the header beside this module; ``--check`` exits 1 when
the file differs from what it would write (a test runs that).
"""
from __future__ import annotations

import argparse
import itertools
import re
import sys
from pathlib import Path
from types import SimpleNamespace

from . import dynamics

HEADER = Path(__file__).with_name('_dynamics.h')


class Tracer:
    """The statements of one traced function, in the order they were performed."""

    def __init__(self):
        self.lines = []
        self.count = 0

    def emit(self, expr: str, checked: str | None = None) -> 'Sym':
        name = f't{self.count}'
        self.count += 1
        if checked is not None:
            self.lines.append(f'if (isinf({checked})) return -1;')
        self.lines.append(f'const double {name} = {expr};')
        return Sym(self, name)


def _c(v) -> str:
    """A C operand: a symbol's name, or a Python number as a C double literal."""
    if isinstance(v, Sym):
        return v.name
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TypeError(f'cannot trace {v!r}')
    return repr(float(v))


class Sym:
    """A double in the traced C function: arithmetic on it records the operation."""

    __slots__ = ('tracer', 'name')

    def __init__(self, tracer: Tracer, name: str):
        self.tracer, self.name = tracer, name

    def _op(self, a, op, b):
        return self.tracer.emit(f'{_c(a)} {op} {_c(b)}')

    def __add__(self, o): return self._op(self, '+', o)            # noqa: E704
    def __radd__(self, o): return self._op(o, '+', self)           # noqa: E704
    def __sub__(self, o): return self._op(self, '-', o)            # noqa: E704
    def __rsub__(self, o): return self._op(o, '-', self)           # noqa: E704
    def __mul__(self, o): return self._op(self, '*', o)            # noqa: E704
    def __rmul__(self, o): return self._op(o, '*', self)           # noqa: E704
    def __truediv__(self, o): return self._op(self, '/', o)        # noqa: E704
    def __rtruediv__(self, o): return self._op(o, '/', self)       # noqa: E704
    def __neg__(self): return self.tracer.emit(f'-{self.name}')    # noqa: E704

    def __bool__(self):
        raise TypeError('a traced value decides nothing: the definition may branch on the '
                        'model variant only')


def _functions(tracer: Tracer) -> SimpleNamespace:
    """The elementary functions on symbols (the C library's, as math's are)."""
    def call(name, checked=False):
        def fn(v):
            return tracer.emit(f'{name}({_c(v)})', _c(v) if checked else None)
        return fn

    def floor_at(v, low):
        return tracer.emit(f'({_c(v)} < {_c(low)} ? {_c(low)} : {_c(v)})')
    return SimpleNamespace(sin=call('sin', True), cos=call('cos', True), tanh=call('tanh'),
                           abs=call('fabs'), floor_at=floor_at)


def variants(flags: tuple) -> list:
    """Every combination of the variant flags, as dicts, in the order of their index (flag i
    is bit i)."""
    return [dict(zip(flags, bits[::-1]))
            for bits in itertools.product((False, True), repeat=len(flags))]


def index_expr(flags: tuple, field: str = 'k') -> str:
    """The C expression of a variant's index from the struct's flag fields."""
    return ' | '.join(f'({field}->{n} ? {1 << i} : 0)' for i, n in enumerate(flags))


def _trace(fn, constants: tuple, flags: dict, args: list, outputs: int):
    """Trace ``fn(f, k, *args)``; returns (the statements, the returned values' C operands)."""
    tr = Tracer()
    k = SimpleNamespace(**{n: Sym(tr, f'k->{n}') for n in constants}, **flags)
    out = fn(_functions(tr), k, *[_bind(tr, a) for a in args])
    assert len(out) == outputs
    results = [_c(v) for v in out]
    return _live(tr.lines, results), results


def _live(lines: list, results: list) -> list:
    """The statements a result depends on, in order (a value the variant computes and never
    uses, a thrust on a locked axis, goes; with it the check of its argument, which Python,
    computing it, would have made too)."""
    used, kept = set(results), set()
    for i in range(len(lines) - 1, -1, -1):
        ln = lines[i]
        if ln.startswith('const double '):
            name, expr = ln[len('const double '):].split(' = ', 1)
            if name in used:
                used.update(re.findall(r'\bt\d+\b', expr))
                kept.add(i)
        elif i + 1 in kept:                 # a check, of the statement after it
            kept.add(i)
    return [ln for i, ln in enumerate(lines) if i in kept]


def _bind(tr: Tracer, arg):
    """Symbols for a traced function's argument: a name, or a sequence of names."""
    if isinstance(arg, (list, tuple)):
        return tuple(Sym(tr, a) for a in arg)
    return Sym(tr, arg)


def _function(name: str, signature: str, lines: list, outputs: list, out: str) -> list:
    body = ['    ' + ln for ln in lines]
    body += [f'    {out}[{i}] = {v};' for i, v in enumerate(outputs)]
    return [f'static int {name}({signature})', '{'] + body + ['    return 0;', '}', '']


def generate() -> str:
    """The text of ``_dynamics.h``."""
    lines = ['/* GENERATED by trms_plant.codegen from trms_plant/dynamics.py: do not edit.',
             ' * python -m trms_plant.codegen writes it again. Each function is one variant',
             ' * of the definition, every operation in the order Python performs it; 0, or -1',
             ' * for an infinite argument of sin or cos (math.sin\'s ValueError). */', '']
    x = [f'x[{i}]' for i in range(7)]
    d = [f'd[{i}]' for i in range(4)]
    rhs_sig = ('const Rk4 *k, const double *x, double u1, double u2, const double *d, '
               'double *dx')
    names = []
    for i, flags in enumerate(variants(dynamics.RHS_FLAGS)):
        body, outs = _trace(dynamics.rhs, dynamics.RHS_CONSTANTS, flags, [x, 'u1', 'u2', d], 7)
        names.append(f'rhs_{i}')
        lines += [f'/* rhs, {_describe(flags)} */']
        lines += _function(f'rhs_{i}', rhs_sig, body, outs, 'dx')
    lines += ['typedef int (*RhsFn)(' + rhs_sig + ');',
              f'static const RhsFn RHS[{len(names)}] = {{{", ".join(names)}}};',
              f'#define RHS_INDEX(k) ({index_expr(dynamics.RHS_FLAGS)})', '']
    names = []
    sig = 'const Terms *k, const double *x, double *out'
    for i, flags in enumerate(variants(dynamics.TERMS_FLAGS)):
        body, outs = _trace(dynamics.output_terms, dynamics.TERMS_CONSTANTS, flags, [x],
                            len(dynamics.TERMS))
        names.append(f'terms_{i}')
        lines += [f'/* output_terms, {_describe(flags)} */']
        lines += _function(f'terms_{i}', sig, body, outs, 'out')
    lines += ['typedef int (*TermsFn)(' + sig + ');',
              f'static const TermsFn TERMS[{len(names)}] = {{{", ".join(names)}}};',
              f'#define TERMS_INDEX(k) ({index_expr(dynamics.TERMS_FLAGS)})', '']
    return '\n'.join(lines)


def _describe(flags: dict) -> str:
    return ', '.join(f'{n} {int(v)}' for n, v in flags.items())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description='Write (or check) trms_plant/_dynamics.h.')
    ap.add_argument('--check', action='store_true',
                    help='exit 1 if the header differs from what would be written')
    args = ap.parse_args(argv)
    text = generate()
    if args.check:
        current = HEADER.read_text() if HEADER.is_file() else ''
        if current != text:
            print(f'{HEADER}: stale; python -m trms_plant.codegen writes it', file=sys.stderr)
            return 1
        return 0
    HEADER.write_text(text)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
