"""The compiled kernels (trms_plant/_kernels.c) give the Python functions' bits, for every variant
of the model: the RK4 step, and the outputs' derivatives the laws and the observer invert; a
whole closed-loop run is the same with either."""
import os
import shutil
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from trms_plant import model
from trms_plant.linearization import make_output_derivatives
from trms_plant.model import make_rhs, make_stepper
from trms_plant.params import PARAMETER_NAMES, load_parameter_set

if model.Rk4 is None:
    # Built with the package wherever there is a C compiler: missing there, the build broke.
    if shutil.which('cc') or shutil.which('gcc'):
        raise AssertionError('trms_plant._kernels is not built although a C compiler is here: '
                             'see the package build\'s output (pip install -e src/trms_plant)')
    pytest.skip('no C compiler: the model runs in Python', allow_module_level=True)

VARIANTS = [(set_name, fidelity, locked, v)
            for set_name in ('seed', 'feedback_33_949')
            for fidelity in ('seed', 'full')
            for locked in ('none', 'pitch', 'yaw')
            for v in (1e-3, 0.05)]


def random_points(rng, n):
    """States across and beyond the rig's range (signs of both rotors and rates, the stops'
    angles), voltages and disturbances, none of them zero."""
    scale = np.array([1.2, 4.0, 3.0, 4.0, 8.0, 8.0, 0.3])
    for _ in range(n):
        yield (tuple(float(v) for v in rng.uniform(-1, 1, 7) * scale),
               float(rng.uniform(-2.5, 2.5)), float(rng.uniform(-2.5, 2.5)),
               tuple(float(v) for v in rng.uniform(-0.5, 0.5, 4)))


@pytest.mark.parametrize('set_name, fidelity, locked, v', VARIANTS)
def test_the_compiled_step_has_the_python_steps_bits(set_name, fidelity, locked, v):
    p = load_parameter_set(set_name)
    compiled = make_stepper(p, fidelity, locked, v, compiled=True)
    python = make_stepper(p, fidelity, locked, v, compiled=False)
    rhs = make_rhs(p, fidelity, locked, v)
    kernel_rhs = compiled.__self__.rhs
    rng = np.random.default_rng(VARIANTS.index((set_name, fidelity, locked, v)))
    for x, u1, u2, d in random_points(rng, 300):
        assert kernel_rhs(x, u1, u2, d) == rhs(x, u1, u2, d)
        for h in (1e-3, 2.5e-4, 0.02):
            assert compiled(x, u1, u2, d, h) == python(x, u1, u2, d, h), (x, u1, u2, d, h)


def test_the_compiled_step_refuses_what_the_python_step_cannot_take():
    step = make_stepper(load_parameter_set('seed'), compiled=True)
    with pytest.raises(ValueError, match='x: 7 values'):
        step((0.0,) * 6, 0.0, 0.0, (0.0,) * 4, 1e-3)
    with pytest.raises(TypeError):
        step((0.0,) * 7, 'a', 0.0, (0.0,) * 4, 1e-3)


def test_a_batch_steps_in_python():
    p = load_parameter_set('seed')
    batch = replace(p, **{n: np.full(3, getattr(p, n)) for n in PARAMETER_NAMES})
    assert not hasattr(make_stepper(batch, compiled=True), '__self__')


TERMS_VARIANTS = [(set_name, fidelity, coupling, partials)
                  for set_name in ('seed', 'feedback_33_949')
                  for fidelity in ('seed', 'full')
                  for coupling in (True, False)
                  for partials in (False, True)]


@pytest.mark.parametrize('set_name, fidelity, coupling, partials', TERMS_VARIANTS)
def test_the_compiled_output_derivatives_have_the_python_bits(set_name, fidelity, coupling,
                                                              partials):
    p = load_parameter_set(set_name)
    compiled = make_output_derivatives(p, fidelity, coupling, partials, compiled=True)
    python = make_output_derivatives(p, fidelity, coupling, partials, compiled=False)
    assert compiled.__self__.__class__ is model.OutputDerivatives
    rng = np.random.default_rng(TERMS_VARIANTS.index((set_name, fidelity, coupling, partials)))
    points = [x for x, *_ in random_points(rng, 400)]
    # where the gyroscopic factor of g11 is floored (|phi'| beyond 1/Kgy), and at rest
    points += [(0.3, 0.5, 0.1, 40.0, 2.0, -1.0, 0.1), (0.3, 0.5, 0.1, -40.0, -2.0, 1.0, 0.1),
               (0.0,) * 7]
    for x in points:
        assert compiled(x) == python(x), x
    assert len(compiled(points[0])) == (12 if partials else 7)


def test_the_compiled_output_derivatives_fail_where_the_python_ones_do():
    p = load_parameter_set('seed')
    compiled = make_output_derivatives(p, compiled=True)
    python = make_output_derivatives(p, compiled=False)
    inf = (float('inf'), 0.0, 0.0, 0.0, 1.0, 1.0, 0.0)
    for f in (compiled, python):
        with pytest.raises(ValueError, match='math domain error'):
            f(inf)                  # math.sin refuses an infinite angle
    # a NaN angle passes through: NaN in pitch's terms, yaw's as they are
    nan = (float('nan'), 0.1, 0.0, 0.2, 1.0, 1.0, 0.0)
    assert [v != v for v in compiled(nan)] == [v != v for v in python(nan)]
    assert compiled(nan)[0] != compiled(nan)[0] and compiled(nan)[1] == python(nan)[1]
    with pytest.raises(ValueError, match='x: 7 values'):
        compiled((0.0,) * 6)
    batch = replace(p, **{n: np.full(3, getattr(p, n)) for n in PARAMETER_NAMES})
    assert not hasattr(make_output_derivatives(batch, compiled=True), '__self__')


CLOSED_LOOP = """
import sys, numpy as np
from trms_engines.engine import Engine
from trms_bringup.scenario import load_scenario, scenario_from_mapping, scenario_mapping
from trms_plant import model
scn = load_scenario(sys.argv[1], duration=3.0)
if sys.argv[3] != 'truth':
    d = scenario_mapping(scn)
    d['controller']['source'] = sys.argv[3]
    scn = scenario_from_mapping(d)
d = Engine(scn.config).run()
rows = [d.measurement, d.truth, d.command, d.applied]
np.save(sys.argv[2], np.hstack(rows + ([d.estimate] if d.estimate is not None else [])))
print(model.compiled_kernels_available())
"""


@pytest.mark.parametrize('scenario, source', [('case41_step_disturbance', 'truth'),
                                              ('rig_model_full', 'truth'),
                                              ('case41_step_disturbance', 'observer')])
def test_a_closed_loop_run_is_the_same_compiled_or_not(tmp_path, scenario, source):
    out = {}
    for pure in ('1', '0'):
        path = tmp_path / f'{pure}.npy'
        env = dict(os.environ, TRMS_PURE_PYTHON=pure)
        got = subprocess.run([sys.executable, '-c', CLOSED_LOOP, scenario, str(path), source],
                             env=env, capture_output=True, text=True, timeout=120)
        assert got.returncode == 0, got.stderr
        assert got.stdout.split() == [str(pure == '0')]
        out[pure] = np.load(path)
    assert out['1'].shape == (3000, 13 if source == 'truth' else 20)
    assert np.array_equal(out['1'], out['0'])
