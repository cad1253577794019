"""The under-resolved-mode warning: the bound is the midpoint rule's 1 % phase error."""

import numpy as np
import pytest

from beamrig import config
from beamrig.model.energy_scheme import EnergyScheme
from beamrig.model.resolution import (PHASE_TOLERANCE, frequency_ratio, omega_dt_bound,
                                      under_resolved, undamped_frequencies)


def test_bound_is_one_percent_of_frequency():
    bound = omega_dt_bound()
    assert 1 - frequency_ratio(bound) == pytest.approx(PHASE_TOLERANCE, rel=1e-9)
    assert bound == pytest.approx(np.sqrt(12 * PHASE_TOLERANCE), rel=0.02)  # leading term


def test_midpoint_mode_turns_at_the_predicted_frequency(paper_config_path):
    """A clamped eigenmode stepped at ωΔt = 1.2 rotates at ω_d = (2/Δt) arctan(ωΔt/2)."""
    cfg = config.load(paper_config_path, ["sim.scheme=energy", "sim.base=clamped"])
    omega = undamped_frequencies(cfg, "clamped")[0]
    dt = 1.2 / omega
    cfg = config.load(paper_config_path, ["sim.scheme=energy", "sim.base=clamped",
                                          f"time.dt={dt}", "time.duration=100"])
    plant = EnergyScheme(cfg)
    from scipy.linalg import eigh
    m = plant.matrices
    _, vec = eigh(m.stiffness[:-1, :-1], m.mass[:-1, :-1])
    plant._z[:] = 0.0
    plant._z[: cfg.nodes - 1] = vec[:, 0]
    tip = []
    for _ in range(400):
        plant.step(0.0)
        tip.append(plant.tip_displacement)
    crossings = np.nonzero(np.diff(np.sign(tip)))[0]
    period_steps = 2 * np.mean(np.diff(crossings))
    assert 2 * np.pi / (period_steps * dt) == pytest.approx(omega * frequency_ratio(1.2), rel=2e-3)


def test_warning_names_the_modes(paper_config_path):
    slender = config.load(paper_config_path, ["sim.scheme=energy", "model.eps=4.3e-6",
                                              "model.base_mass=1.3e-5", "time.dt=0.0117"])
    (line,) = under_resolved(slender)
    assert "resolves modes 1-2" in line and "modes 3-41" in line
    assert under_resolved(config.load(paper_config_path)) == []  # paper scheme: bounded Δt
    fine = config.load(paper_config_path, ["sim.scheme=energy", "time.dt=0.001"])
    assert under_resolved(fine) == []
