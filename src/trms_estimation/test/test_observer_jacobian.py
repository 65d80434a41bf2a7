"""The observer's model partials against the plant model's right-hand side."""
from dataclasses import replace

import numpy as np
import pytest

from trms_estimation.observer import NonlinearObserver
from trms_plant.model import make_rhs
from trms_plant.params import load_parameter_set


@pytest.mark.parametrize('set_name', ['seed', 'feedback_33_949'])
@pytest.mark.parametrize('fidelity', ['seed', 'full'])
def test_observer_jacobian_is_the_models_by_finite_differences(set_name, fidelity):
    """The observer's injection divides by these partials of the model's accelerations; they
    must be the model's own (central differences of make_rhs, Coulomb friction aside)."""
    p = load_parameter_set(set_name)
    obs = NonlinearObserver(p, fidelity)
    rhs = make_rhs(replace(p, B2psi=0.0, B2phi=0.0), fidelity)   # the linearization has no
    # Coulomb terms
    rng = np.random.default_rng(7)
    zero = (0.0,) * 4
    for _ in range(25):
        x = [rng.uniform(-0.8, 0.8), rng.uniform(-1, 1), rng.uniform(-1, 1),
             rng.uniform(-1, 1), rng.uniform(0.2, 1.0), rng.uniform(0.2, 1.0),
             rng.uniform(-0.05, 0.05)]

        def acc(i, k, h):
            xp = list(x)
            xp[k] += h
            return rhs(tuple(xp), 0.0, 0.0, zero)[i]

        def d(i, k, h=1e-6):
            return (acc(i, k, h) - acc(i, k, -h)) / (2 * h)

        got = obs._derivs(tuple(x))[7:]
        want = (d(1, 0), d(1, 1), d(1, 4), d(3, 3), d(3, 5))
        assert got == pytest.approx(want, rel=1e-5, abs=1e-7)
