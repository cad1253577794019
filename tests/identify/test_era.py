"""ERA on synthetic multi-output free decays: known frequencies and damping, noise, decimation."""

from __future__ import annotations

import numpy as np
import pytest

from beamrig.errors import BeamrigError
from beamrig.identify.era import free_decay_modes


def _decay(fs_hz, zetas, dt, seconds, noise, seed=0):
    t = np.arange(round(seconds / dt)) * dt
    rng = np.random.default_rng(seed)
    rows = []
    for weights in ((1.0, 0.4, 0.2, 0.1), (0.3, -0.9, 0.5, 0.7)):  # two outputs, other mixes
        y = sum(a * np.exp(-z * 2 * np.pi * f * t) * np.cos(2 * np.pi * f * np.sqrt(1 - z * z) * t + a)
                for f, z, a in zip(fs_hz, zetas, weights))
        rows.append(y + noise * rng.standard_normal(t.size))
    return np.vstack(rows)


@pytest.mark.parametrize("dt", [1e-3, 2e-4])  # 2e-4: decimated by 7 before the Hankel matrix
def test_frequencies_and_damping_of_a_noisy_decay(dt):
    fs, zetas = [6.5, 41.0, 115.0, 226.0], [0.02, 0.008, 0.004, 0.002]
    modes = free_decay_modes(_decay(fs, zetas, dt, 8.0, 1e-3), dt, 4)
    assert len(modes) == 4
    for mode, f, z in zip(modes, fs, zetas):
        assert abs(mode.hz / f - 1) < 1e-3
        assert abs(mode.zeta / z - 1) < 0.1
        assert mode.hz_std < 0.01 * f


def test_noise_alone_is_an_error_not_modes():
    rng = np.random.default_rng(3)
    with pytest.raises(BeamrigError):
        free_decay_modes(rng.standard_normal((2, 4000)) * 1e-6 + 1e-9, 1e-3, 3)
