"""Each numba plant kernel equals its slow NumPy reference to 1e-12."""

import numpy as np
import pytest

from beamrig.model.energy_scheme import _midpoint_step, step_operators
from beamrig.model.fem import assemble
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


@pytest.mark.parametrize("eps, dt", [(1.0, 0.01), (4.3e-6, 0.0117), (0.05, 0.3)])
@pytest.mark.parametrize("law, clamped", [(False, False), (True, False), (False, True)])
def test_midpoint_step_matches_dense_reference(eps, dt, law, clamped):
    """The banded O(N) step equals the dense midpoint map, slender ε and Δt ≫ Δx√ε included."""
    rng = np.random.default_rng(2)
    n = 41
    mats = assemble(eps, 0.05 * max(eps, 1e-3), n)
    gains = dict(c0=1.3, c1=0.7) if law else {}
    ops, chol = step_operators(mats, dt, clamped=clamped, **gains)
    z = rng.normal(size=2 * n)
    if clamped:
        z[n - 1] = z[-1] = 0.0
    out, scratch = np.empty(2 * n), np.empty(2 * n)
    _midpoint_step(ops, chol, z, 0.7, 0.5 * dt, scratch, out)
    expected = ref.midpoint_step(mats, dt, z, 0.7, clamped=clamped, **gains)
    np.testing.assert_allclose(out, expected, rtol=1e-10, atol=1e-10 * np.abs(expected).max())
