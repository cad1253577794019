r"""Verification: the observer error w̃ = w − ŵ decays, and behaves like the target system.

Plant: the paper's FD scheme (tests/reference/observer_reference.py), started from
w(x,0) = 0.1(1−x)² sin(1.6π(1−x)) at rest; observer started at 1.5× that shape.
With the complete observer, ṽ = (I − P)⁻¹ w̃ should obey the damped wave
ε ṽ_tt = ṽ_xx, ṽ_x(0) = c̃0 ṽ_t(0), ṽ(1) = 0, whose energy
E = ε/2∫ṽ_t² + 1/2∫ṽ_x² never increases and decays at rate
2σ, σ = b·artanh(min(q, 1/q)), q = c̃0/√ε.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from beamrig import config
from beamrig.model.paper_scheme import PaperScheme
from beamrig.observer.kernel import solve_kernel
from beamrig.observer.observer import Observer
from tests.reference.observer_reference import ReferencePlant, target_energy, volterra_matrix

C0_TILDE = 0.75
ROOT = Path(__file__).resolve().parents[2]


def continuous_rate(eps: float) -> float:
    q = C0_TILDE / math.sqrt(eps)
    return math.atanh(min(q, 1 / q)) / math.sqrt(eps)


def error_run(eps, dx, dt, variant, duration, clamped=False):
    """Times, error norms √Δx‖w̃‖ and target energies E(t_j) of one observer run."""
    kernel = solve_kernel(eps, dx, cache=False)
    x = kernel.x
    shape = 0.1 * (1 - x) ** 2 * np.sin(1.6 * np.pi * (1 - x))
    plant = ReferencePlant(shape, eps=eps, dt=dt, clamped=clamped)
    obs = Observer(kernel, eps=eps, dt=dt, dx=dx, c0_tilde=C0_TILDE, variant=variant,
                   initial_shape=1.5 * shape)
    to_target = np.linalg.inv(np.eye(x.size) - volterra_matrix(np.asarray(kernel.p)))
    obs.step(plant.w[0], plant.phi0, plant.w[-1])  # prime with the current row
    v_prev = to_target @ (plant.prev - obs.previous_shape)
    steps = round(duration / dt)
    norms, energies = np.empty(steps + 1), np.empty(steps)
    norms[0] = math.sqrt(dx) * np.linalg.norm(plant.w - obs.shape)
    for j in range(steps):
        plant.step()
        obs.step(plant.w[0], plant.phi0, plant.w[-1])
        error = plant.w - obs.shape
        v = to_target @ error
        energies[j] = target_energy(v, v_prev, dt, eps)
        norms[j + 1] = math.sqrt(dx) * np.linalg.norm(error)
        v_prev = v
    return dt * np.arange(1, steps + 1), norms, energies


def largest_rise(energies: np.ndarray) -> float:
    """max_t (E(t) − min_{s≤t} E(s)) / E(first): 0 for a non-increasing sequence."""
    return float(np.max(energies - np.minimum.accumulate(energies)) / energies[0])


def energy_decay_rate(t: np.ndarray, energies: np.ndarray) -> float:
    """Amplitude rate σ from the energy ratio over the run: E(T)/E(t_1) = e^{−2σ(T − t_1)}."""
    return math.log(energies[0] / energies[-1]) / (2 * (t[-1] - t[0]))


@pytest.mark.parametrize("variant", ["complete", "paper"])
def test_error_decays_at_eps_1(variant):
    _, norms, _ = error_run(1.0, 0.025, 0.01, variant, duration=10.0)
    assert norms[0] > 0.01
    assert norms[-1] < 2e-3 * norms[0]
    assert np.max(norms[-100:]) < 5e-3 * norms[0]


@pytest.mark.parametrize("eps, ratio, tolerance", [(1.0, 0.4, 5e-4), (0.1, 0.9, 2e-2)])
def test_complete_observer_target_energy_is_non_increasing(eps, ratio, tolerance):
    dx = 0.025
    _, _, energies = error_run(eps, dx, ratio * dx * math.sqrt(eps), "complete", duration=6.0)
    assert energies[-1] < 1e-2 * energies[0]
    assert largest_rise(energies) < tolerance


def test_target_energy_rises_vanish_under_refinement():
    rises = [largest_rise(error_run(1.0, dx, 0.4 * dx, "complete", duration=4.0)[2])
             for dx in (0.025, 0.0125)]
    assert rises[1] < 0.5 * rises[0]


def test_decay_rate_approaches_the_target_systems():
    """Discrete σ over 0–4 s: 0.81 (Δx = 0.025), 0.90 (0.0125) vs b·artanh(0.75) = 0.973."""
    sigma = continuous_rate(1.0)
    rates = [energy_decay_rate(*error_run(1.0, dx, 0.4 * dx, "complete", duration=4.0)[::2])
             for dx in (0.025, 0.0125)]
    assert 0.75 * sigma < rates[0] < rates[1] < 1.02 * sigma
    assert abs(rates[1] - sigma) < 0.6 * abs(rates[0] - sigma)  # first-order approach


def test_paper_variant_fails_the_target_test_at_eps_0_1():
    """Without −c̃0 p(x,0) w̃_t(0) the error system is not the damped wave: at ε = 0.1 it grows."""
    dx, eps = 0.025, 0.1
    dt = 0.9 * dx * math.sqrt(eps)
    _, norms, energies = error_run(eps, dx, dt, "paper", duration=3.0)
    _, norms_ok, energies_ok = error_run(eps, dx, dt, "complete", duration=3.0)
    assert energies_ok[-1] < 1e-2 * energies_ok[0]
    assert largest_rise(energies) > 10.0
    assert energies[-1] > 1e3 * energies[0] and norms[-1] > 100 * norms[0]


def test_error_decays_with_the_project_plant():
    """The documented time-level convention, with beamrig.model.paper_scheme as the plant."""
    cfg = config.load(ROOT / "configs" / "paper.yaml")
    plant = PaperScheme(cfg)
    obs = Observer.from_config(cfg, initial_shape=1.5 * plant.w, kernel=solve_kernel(
        cfg.model.eps, cfg.grid.dx, cache=False))
    obs.step(plant.tip_displacement, plant.tip_rotation, plant.base_position)
    first = np.linalg.norm(plant.w - obs.shape)
    for _ in range(cfg.steps):
        force = -cfg.control.c0 * obs.base_position - cfg.control.c1 * obs.base_velocity
        assert force == pytest.approx(-cfg.control.c0 * plant.base_position
                                      - cfg.control.c1 * plant.base_velocity, abs=1e-15)
        plant.step(force)
        obs.step(plant.tip_displacement, plant.tip_rotation, plant.base_position)
    assert np.linalg.norm(plant.w - obs.shape) < 2e-3 * first
