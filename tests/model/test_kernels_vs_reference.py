"""Each numba plant kernel equals its slow NumPy reference to 1e-12."""

import numpy as np
import pytest

from beamrig.model.actuator import drive_state
from beamrig.model.energy_scheme import _energy_step, step_operators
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
    """The banded O(N) step (the ideal beam: no plant effects) equals the dense midpoint map,
    slender ε and Δt ≫ Δx√ε included; φ stays the element solution of εφ_xx − φ + w_x = 0."""
    rng = np.random.default_rng(2)
    n = 41
    mats = assemble(eps, 0.05 * max(eps, 1e-3), n)
    gains = dict(c0=1.3, c1=0.7) if law else {}
    ops, chol, vec, modal, par = step_operators(mats, dt, clamped=clamped, **gains)
    wv = rng.normal(size=2 * n)
    if clamped:
        wv[n - 1] = wv[-1] = 0.0
    z = np.concatenate([wv, mats.phi_of_w @ wv[:n], mats.phi_of_w @ wv[n:]])
    out = np.empty(4 * n)
    _energy_step(ops, chol, vec, modal, par, drive_state(dt, None, 0.0, 0.0), z, out, 0.7)
    expected = ref.midpoint_step(mats, dt, wv, 0.7, clamped=clamped, **gains)
    np.testing.assert_allclose(out[:2 * n], expected, rtol=1e-10, atol=1e-10 * np.abs(expected).max())
    phi = mats.phi_of_w @ expected[:n]
    np.testing.assert_allclose(out[2 * n:3 * n], phi, rtol=1e-10, atol=1e-10 * np.abs(phi).max())
