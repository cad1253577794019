"""The uncertainties mean what they say: over 50 seeded synthetic tap tests of a known beam
(the analytic shear beam of ``analytic.py``, not beamrig's elements) the truth lies within
±1 σ of ``hz``, ``zeta`` and ``eps`` in 55–80 % of the cases (nominal 68 %).

The beam is ``bench.yaml``'s (ε = 0.2: its frequency ratios fix ε), tapped at the tip (1 mm),
8 s at 1 kHz, sensor noise 20 µm and 200 µrad (so that the frequencies' σ, ~2e-5…8e-5
relative, is above the fit's model floor of 1e-5 and ``eps_std`` is the data's).
"""

from __future__ import annotations

import numpy as np
import pytest

from beamrig import config
from beamrig.identify.era import free_decay_modes
from beamrig.identify.fit import fit_eps_time
from tests.identify.analytic import cached_beam

SEEDS = 50
ZETAS = np.array([0.01, 0.006, 0.004, 0.003, 0.003, 0.003])
SECONDS, RATE_HZ, TIP_M, W_NOISE_M, PHI_NOISE_RAD = 8.0, 1000.0, 1e-3, 20e-6, 200e-6
COVERAGE = (0.55, 0.80)


def _decays():
    """(truth hz, truth ε, one (outputs × samples) decay per seed)."""
    cfg = config.load("embedded:bench")
    scale = cfg.scaling
    beam = cached_beam(cfg.model.eps, 0.0, ZETAS.size)
    hz = np.array([scale.frequency_to_hz(o) for o in beam.omega])
    t = np.arange(round(SECONDS * RATE_HZ)) / RATE_HZ
    w = 2 * np.pi * hz
    wd = w * np.sqrt(1 - ZETAS ** 2)
    q = (beam.w_tip / wd)[:, None] * np.exp(-(ZETAS * w)[:, None] * t) * np.sin(wd[:, None] * t)
    gain = TIP_M / np.max(np.abs(beam.w_tip @ q))  # w in m; φ is the same modal sum's slope
    w_tip, phi_tip = gain * (beam.w_tip @ q), gain * (beam.phi_tip @ q) / scale.length_m
    for seed in range(SEEDS):
        rng = np.random.default_rng(seed)
        yield hz, cfg.model.eps, np.vstack([w_tip + W_NOISE_M * rng.standard_normal(t.size),
                                            phi_tip + PHI_NOISE_RAD * rng.standard_normal(t.size)])


def test_the_uncertainties_are_not_understated():
    """The default suite's quick check (8 seeds, f and ζ of 4 modes pooled): the former
    spread between two ERA orders covered the truth in ~0 % of these."""
    from threadpoolctl import threadpool_limits

    hits = []
    with threadpool_limits(limits=1):
        for seed, (hz, _, y) in enumerate(_decays()):
            if seed == 8:
                break
            modes = free_decay_modes(y, 1.0 / RATE_HZ, 4)
            hits += [abs(m.hz - f) <= m.hz_std for m, f in zip(modes, hz)]
            hits += [abs(m.zeta - z) <= m.zeta_std for m, z in zip(modes, ZETAS)]
    assert 0.4 <= np.mean(hits) <= 0.95


@pytest.mark.slow  # 50 identifications: ~40 s on a quiet host, minutes on a busy one
def test_one_sigma_covers_the_truth_in_55_to_80_percent():
    from threadpoolctl import threadpool_limits

    hits = {"hz": [], "zeta": [], "eps": []}
    with threadpool_limits(limits=1):
        for hz, eps, y in _decays():
            modes = free_decay_modes(y, 1.0 / RATE_HZ, 4)
            assert len(modes) == 4
            for mode, f, z in zip(modes, hz, ZETAS):
                hits["hz"].append(abs(mode.hz - f) <= mode.hz_std)
                hits["zeta"].append(abs(mode.zeta - z) <= mode.zeta_std)
            fit = fit_eps_time(np.array([m.hz for m in modes]), np.array([m.hz_std for m in modes]), 0.1)
            assert fit.numbers == (1, 2, 3, 4) and fit.eps_determined
            hits["eps"].append(abs(fit.eps - eps) <= fit.eps_std)
    coverage = {k: float(np.mean(v)) for k, v in hits.items()}
    print(f"coverage of ±1 σ over {SEEDS} seeds: {coverage}")  # the figure the README quotes
    for name, value in coverage.items():
        assert COVERAGE[0] <= value <= COVERAGE[1], f"{name}: {value:.0%} within ±1 σ"
