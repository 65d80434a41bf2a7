"""The compiled controller period (trms_control/_kernels.c) gives the Python law's bits: the
command and every state value after every period, for every law and variant, through
saturation, the terminal surface's core, law switches (bumpless offsets) and resets; it raises
what the Python law raises; a batch and TRMS_PURE_PYTHON=1 keep the Python law."""
import shutil
import struct
from dataclasses import replace

import numpy as np
import pytest

from trms_control import laws
from trms_control.laws import (Controller, IntegralSurface, LinearSurface, SignReaching,
                               SlidingAxis)
from trms_control.params import controller_config
from trms_plant.params import PARAMETER_NAMES

if laws.SlidingModeLaw is None:
    # Built with the package wherever there is a C compiler: missing there, the build broke.
    if shutil.which('cc') or shutil.which('gcc'):
        raise AssertionError('trms_control._kernels is not built although a C compiler is '
                             'here: see the package build\'s output (pip install -e '
                             'src/trms_control)')
    pytest.skip('no C compiler: the laws run in Python', allow_module_level=True)

# law, gain overrides per axis (the variants a gain decides), switched-to law
VARIANTS = [
    ('smc', {}, 'ismc'),
    ('smc', {'c0': 0.05}, 'sta'),                       # the optional integral term
    ('ismc', {}, 'tsmc'),
    ('ismc', {'boundary': 0.0}, 'smc'),                 # the pure sign: discontinuous
    ('tsmc', {}, 'sta'),
    ('tsmc', {'c0': 0.05, 'boundary': 0.0}, 'ismc'),
    ('sta', {}, 'smc'),
    ('sta', {'c0': 0.05}, 'tsmc'),
]
DESIGNS = [('seed', 'cancel'), ('full', 'cancel'), ('seed', 'disturbance')]


def bits(values) -> bytes:
    """The exact bits (0.0 and -0.0 differ, a NaN equals itself)."""
    values = tuple(values)
    return struct.pack(f'{len(values)}d', *values)


def pair(law, overrides, fidelity='seed', decoupling='cancel', params=None):
    spec = {'law': law, 'model_fidelity': fidelity, 'decoupling': decoupling,
            'gains': {law: {'pitch': dict(overrides), 'yaw': dict(overrides)}}}
    compiled, python = (Controller(controller_config(spec)) for _ in range(2))
    if params is not None:
        compiled.config.params = python.config.params = params
    python._compiled = False
    assert compiled._compiled
    return compiled, python


def inputs(rng, n):
    """States and references from rest to far beyond the rig (so the clamp, the anti-windup
    and the terminal surface's core |e| < eps all happen), none of them exact zeros."""
    scale = np.array([1.2, 4.0, 3.0, 4.0, 8.0, 8.0, 0.3])
    for k in range(n):
        size = 10.0 ** rng.uniform(-5.0, 0.3)
        x = tuple(float(v) for v in rng.uniform(-1, 1, 7) * scale * size)
        ref = tuple(tuple(float(v) for v in rng.uniform(-1, 1, 4) * size) for _ in range(2))
        yield x, ref


def same(compiled, python):
    assert bits(compiled.u) == bits(python.u)
    assert bits(compiled.state_values()) == bits(python.state_values())
    assert compiled.law == python.law


@pytest.mark.parametrize('fidelity, decoupling', DESIGNS)
@pytest.mark.parametrize('law, overrides, other', VARIANTS)
def test_the_compiled_period_has_the_python_bits(law, overrides, other, fidelity, decoupling):
    compiled, python = pair(law, overrides, fidelity, decoupling)
    rng = np.random.default_rng(VARIANTS.index((law, overrides, other)))
    saturated = 0
    for k, (x, ref) in enumerate(inputs(rng, 900)):
        if k in (300, 600):         # a switch there and back: new axes, bumpless offsets
            to = other if k == 300 else law
            for c in (compiled, python):
                c.switch(to, x, ref)
            same(compiled, python)
        if k == 450:
            for c in (compiled, python):
                c.reset()
        dt = 1e-3 if k % 7 else 4e-3        # realtime may advance by more than a period
        u = compiled.update(k * 1e-3, dt, x, ref)
        assert bits(u) == bits(python.update(k * 1e-3, dt, x, ref)), k
        same(compiled, python)
        saturated += abs(u[0]) >= compiled.config.u_max
    assert 0 < saturated < 900      # both sides of the clamp were crossed
    assert compiled._law is not None and compiled._law_key[0] is compiled.axes[0]


def test_the_compiled_period_raises_what_the_python_law_raises():
    base = controller_config({'law': 'ismc'}).params
    # b1 = 0: at tau1 = 0 the pitch gain g11 is zero, and the inversion divides by it
    compiled, python = pair('ismc', {}, params=replace(base, b1=0.0))
    x, ref = (0.1, 0.2, 0.3, 0.4, 0.0, 1.0, 0.0), ((0.0,) * 4, (0.0,) * 4)
    for c in (compiled, python):
        with pytest.raises(ZeroDivisionError):
            c.update(0.0, 1e-3, x, ref)
    same(compiled, python)          # what had been written before the division, on both
    # an infinite angle: the model terms refuse it as math.sin does
    compiled, python = pair('ismc', {})
    for c in (compiled, python):
        with pytest.raises(ValueError, match='math domain error'):
            c.update(0.0, 1e-3, (float('inf'),) + (0.0,) * 6, ref)
    # the terminal surface's e^3 beyond the largest float
    compiled, python = pair('tsmc', {})
    for c in (compiled, python):
        with pytest.raises(OverflowError):
            c.update(0.0, 1e-3, (1e120,) + (0.0,) * 6, ref)
    with pytest.raises(TypeError):
        compiled.update(0.0, 'a', x, ref)


def test_what_the_compiled_period_does_not_take_stays_in_python(monkeypatch):
    # a batch (parameters and gains as arrays, one element per run)
    cfg = controller_config({'law': 'ismc'})
    batch = replace(cfg.params, **{n: np.full(3, getattr(cfg.params, n))
                                   for n in PARAMETER_NAMES})
    assert not Controller(replace(cfg, params=batch))._compiled

    class Surface(IntegralSurface):     # an axis of a class of its own
        pass

    c = Controller(controller_config({'law': 'ismc'}))
    old = c.axes[0]
    c.axes = [SlidingAxis(Surface(old.surface.a0, old.surface.a1, old.surface.a2),
                          old.reaching), c.axes[1]]
    assert c._compiled_law() is None
    ref = ((0.1, 0.0, 0.0, 0.0), (0.2, 0.0, 0.0, 0.0))
    assert c.update(0.0, 1e-3, (0.0,) * 7, ref) == c.u
    # axes built by hand with integer gains: the Python law takes them, so the twin leaves them
    c.axes = [SlidingAxis(LinearSurface(2, 3), SignReaching(1)), c.axes[1]]
    assert c._compiled_law() is None
    assert c.update(0.0, 1e-3, (0.0,) * 7, ref) == c.u
    # only that refusal falls back (its own exception); any other error of the twin's
    # construction is the Python's to see

    def kinds(axes):
        return tuple(k for ax in axes for k in (laws.SURFACE_KINDS[type(ax.surface)],
                                                laws.REACHING_KINDS[type(ax.reaching)]))
    hand, floats = tuple(c.axes), (old, c.axes[1])
    with pytest.raises(laws.GainNotFloat, match='a float gain expected'):
        laws.SlidingModeLaw(terms=c._model(), axes=hand, kinds=kinds(hand), u_max=2.5,
                            bumpless_tau=0.0)
    with pytest.raises(TypeError, match='a callable expected') as err:
        laws.SlidingModeLaw(terms=None, axes=floats, kinds=kinds(floats), u_max=2.5,
                            bumpless_tau=0.0)
    assert not isinstance(err.value, laws.GainNotFloat)
    # the switch that turns every compiled kernel off
    monkeypatch.setenv('TRMS_PURE_PYTHON', '1')
    assert not Controller(controller_config({'law': 'ismc'}))._compiled
