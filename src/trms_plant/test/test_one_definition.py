"""The model written once (trms_plant/dynamics.py): the compiled kernels' C is generated from it
and current, it decides only the model's variant (never on a value), and its sensitivities to
the parameters are the derivatives of the same right-hand side."""
import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from trms_plant import codegen, dynamics
from trms_plant.model import make_rhs
from trms_plant.params import PARAMETER_NAMES, load_parameter_set


def test_the_generated_headers_are_what_the_definition_gives():
    for path, make in codegen.GENERATED:
        assert path.read_text() == make(), \
            f'trms_plant/{path.name} is stale: python -m trms_plant.codegen'
    assert codegen.main(['--check']) == 0
    lanes = codegen.generate_lanes()
    assert lanes.count('static void rhs_lanes_') == 2 ** len(dynamics.RHS_FLAGS)


def test_every_variant_is_one_generated_function_indexed_by_its_flags():
    text = codegen.generate()
    assert text.count('static int rhs_') == 2 ** len(dynamics.RHS_FLAGS)
    assert text.count('static int terms_') == 2 ** len(dynamics.TERMS_FLAGS)
    # a locked pitch computes no pitch acceleration: no sin of psi in that variant
    locked = dict(full=True, coulomb1=True, coulomb2=True, pitch_free=False, yaw_free=True)
    ops, _ = codegen.trace('rhs', tuple(locked.items()))
    assert not any(op == 'sin' for _, op, _ in ops) and any(op == 'tanh' for _, op, _ in ops)
    # the Python form of a variant is the definition evaluated as it stands, bit for bit
    p = load_parameter_set('feedback_33_949')
    k = dynamics.rhs_constants(p, 'full', 'pitch')
    x, d = (0.3, -0.4, 0.7, 0.9, 2.1, -1.3, 0.02), (0.0, 0.1, 0.0, -0.1)
    assert codegen.python_rhs(k, dynamics.MATH)(x, 1.1, -0.6, d) == dynamics.rhs(
        dynamics.MATH, SimpleNamespace(**k), x, 1.1, -0.6, d)


def test_a_branch_on_a_value_cannot_be_traced():
    tr = codegen.Tracer()
    with pytest.raises(TypeError, match='decides nothing'):
        bool(codegen.Sym(tr, 'x[0]') * 2.0)


@pytest.mark.parametrize('fidelity', ['seed', 'full'])
def test_the_sensitivities_are_the_right_hand_side_s_derivatives(fidelity):
    p = load_parameter_set('feedback_33_949')
    x, u1, u2, d = (0.3, -0.4, 0.7, 0.9, 2.1, -1.3, 0.02), 1.1, -0.6, (0.0, 0.1, 0.0, -0.1)
    names = [n for n in PARAMETER_NAMES]
    dx, grad = dynamics.rhs_sensitivities(p, names, x, u1, u2, d, fidelity)
    assert np.array_equal(dx, make_rhs(p, fidelity, coulomb_velocity=1e-3)(x, u1, u2, d))
    for i, n in enumerate(names):
        v = getattr(p, n)
        h = 1e-6 * max(abs(v), 1e-3)
        up = np.array(make_rhs(replace(p, **{n: v + h}), fidelity)(x, u1, u2, d))
        dn = np.array(make_rhs(replace(p, **{n: v - h}), fidelity)(x, u1, u2, d))
        fd = (up - dn) / (2 * h)
        assert np.allclose(grad[i], fd, rtol=1e-5, atol=1e-7), (n, grad[i], fd)
    assert not math.isclose(float(np.abs(grad).sum()), 0.0)


def test_the_compiled_batch_of_runs_is_the_numpy_batch_to_rounding(monkeypatch):
    """model.simulate_batch (identification's shooting segments): the generated rhs over
    vector lanes (_lanes.h) for B runs, split over threads, gives the numpy batch form's
    trajectories and last states, each run's independent of the others."""
    from trms_plant import model
    from trms_plant.params import PlantParams
    if model._simulate_batch is None:
        pytest.skip('the kernels are not built here')
    rng = np.random.default_rng(3)
    base = load_parameter_set('feedback_33_949')
    runs = [replace(base, a1=base.a1 * f, B2phi=base.B2phi * f) for f in rng.uniform(0.8, 1.2, 9)]
    p = PlantParams(name='batch', **{n: np.array([getattr(r, n) for r in runs])
                                     for n in PARAMETER_NAMES})
    x0 = tuple(rng.uniform(-0.3, 0.3, 9) for _ in range(7))
    v1, v2 = rng.uniform(-1.0, 1.5, (9, 400)), rng.uniform(-1.0, 1.0, (9, 400))
    for fidelity in ('seed', 'full'):
        end, end1, end_numpy = np.empty((7, 9)), np.empty((7, 9)), np.empty((7, 9))
        compiled = model.simulate_batch(p, fidelity, 1e-3, x0, v1, v2, 1e-3, threads=2,
                                        final=end)
        assert np.array_equal(compiled, model.simulate_batch(p, fidelity, 1e-3, x0, v1, v2,
                                                             1e-3, threads=1, final=end1))
        assert np.array_equal(end, end1)
        with monkeypatch.context() as m:
            m.setattr(model, '_simulate_batch', None)
            numpy = model.simulate_batch(p, fidelity, 1e-3, x0, v1, v2, 1e-3, final=end_numpy)
        assert compiled.shape == (9, 400, 2)
        assert np.allclose(compiled, numpy, rtol=0, atol=1e-12), fidelity
        assert np.allclose(end, end_numpy, rtol=0, atol=1e-12), fidelity
        assert np.array_equal(end[[0, 2]], compiled[:, -1].T)       # the last step's angles
        assert np.abs(np.diff(compiled[..., 0], axis=1)).max() > 1e-5     # it moved
        # a run's result is its own, whatever its place in the batch (the vector lanes and
        # their padding): the runs reversed, and run 4 alone, give the same bits
        order = np.arange(9)[::-1]
        rev = PlantParams(name='batch', **{n: getattr(p, n)[order] for n in PARAMETER_NAMES})
        back = model.simulate_batch(rev, fidelity, 1e-3, tuple(v[order] for v in x0),
                                    v1[order], v2[order], 1e-3, threads=1)
        assert np.array_equal(back[order], compiled)
        one = PlantParams(name='one', **{n: getattr(p, n)[4:5] for n in PARAMETER_NAMES})
        alone = model.simulate_batch(one, fidelity, 1e-3, tuple(v[4:5] for v in x0),
                                     v1[4:5], v2[4:5], 1e-3, threads=1)
        assert np.array_equal(alone[0], compiled[4])
        # runs that share voltages read them from one row: the same bits as their own copies
        shared = model.simulate_batch(p, fidelity, 1e-3, x0, v1[[2, 5]], v2[[2, 5]], 1e-3,
                                      rows=np.array([0, 1, 0, 1, 0, 1, 0, 1, 0]))
        copies = model.simulate_batch(p, fidelity, 1e-3, x0, v1[[2, 5] * 4 + [2]],
                                      v2[[2, 5] * 4 + [2]], 1e-3)
        assert np.array_equal(shared, copies)
        with pytest.raises(ValueError, match='row'):
            model.simulate_batch(p, fidelity, 1e-3, x0, v1[:2], v2[:2], 1e-3,
                                 rows=np.full(9, 2))
