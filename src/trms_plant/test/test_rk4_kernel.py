"""The compiled RK4 step (trms_plant/_rk4.c) gives the Python step's bits, for every variant of
the model, and a whole closed-loop run is the same with either."""
import os
import shutil
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from trms_plant import model
from trms_plant.model import make_rhs, make_stepper
from trms_plant.params import PARAMETER_NAMES, load_parameter_set

if model.Rk4 is None:
    # Built with the package wherever there is a C compiler: missing there, the build broke.
    if shutil.which('cc') or shutil.which('gcc'):
        raise AssertionError('trms_plant._rk4 is not built although a C compiler is here: '
                             'see the package build\'s output (pip install -e src/trms_plant)')
    pytest.skip('no C compiler: the plant steps in Python', allow_module_level=True)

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


CLOSED_LOOP = """
import sys, numpy as np
from trms_bringup.engine import run_scenario
from trms_bringup.scenario import load_scenario
from trms_plant import model
d = run_scenario(load_scenario(sys.argv[1], duration=3.0))
np.save(sys.argv[2], np.hstack([d.measurement, d.truth, d.command, d.applied]))
print(model.compiled_step_available())
"""


@pytest.mark.parametrize('scenario', ['case41_step_disturbance', 'rig_model_full'])
def test_a_closed_loop_run_is_the_same_with_either_step(tmp_path, scenario):
    out = {}
    for pure in ('1', '0'):
        path = tmp_path / f'{pure}.npy'
        env = dict(os.environ, TRMS_PURE_PYTHON=pure)
        got = subprocess.run([sys.executable, '-c', CLOSED_LOOP, scenario, str(path)], env=env,
                             capture_output=True, text=True, timeout=120)
        assert got.returncode == 0, got.stderr
        assert got.stdout.split() == [str(pure == '0')]
        out[pure] = np.load(path)
    assert out['1'].shape[0] == 3000
    assert np.array_equal(out['1'], out['0'])
