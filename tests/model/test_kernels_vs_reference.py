"""Each numba plant kernel equals its slow NumPy reference to 1e-12."""

import numpy as np
import pytest

from beamrig.model.energy_scheme import _affine_step
from beamrig.model.paper_scheme import _paper_step, tip_weights
from tests.reference import plant_reference as ref


@pytest.mark.parametrize("eps", [1.0, 0.25, 0.05])
@pytest.mark.parametrize("clamped", [False, True])
def test_paper_step_matches_reference(eps, clamped):
    rng = np.random.default_rng(1)
    n, dx = 41, 0.025
    dt = 0.9 * dx * np.sqrt(eps)
    x = np.linspace(0, 1, n)
    w_prev, w_cur = rng.normal(size=n), rng.normal(size=n)
    b = 1 / np.sqrt(eps)
    out = np.empty(n)
    _paper_step(w_prev, w_cur, out, dt, dx, eps, 0.05, 0.3, clamped, np.sinh(b * x), np.cosh(b * x),
                tip_weights(x, b), -1 / dx + b * np.tanh(b) - 0.5 * b * b * dx)
    expected = ref.paper_step(w_prev, w_cur, dt=dt, dx=dx, eps=eps, mass=0.05, force=0.3,
                              clamped=clamped)
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


def test_affine_step_matches_reference():
    rng = np.random.default_rng(2)
    a, b, z = rng.normal(size=(30, 30)), rng.normal(size=30), rng.normal(size=30)
    out = np.empty(30)
    _affine_step(a, b, z, 0.7, out)
    np.testing.assert_allclose(out, ref.affine_step(a, b, z, 0.7), rtol=1e-12, atol=1e-12)
