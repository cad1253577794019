"""The structure-preserving scheme's discrete energy identity holds to round-off."""

import numpy as np
import pytest

from beamrig import config
from beamrig.model.energy_scheme import EnergyScheme


def _cfg(path, *overrides):
    return config.load(path, ["sim.scheme=energy", *overrides])


def _energy_drift(plant, steps=1000):
    """max |V^n − V^0| over ``steps`` unforced steps."""
    e0 = plant.storage()
    drift = 0.0
    for _ in range(steps):
        plant.step(0.0)
        drift = max(drift, abs(plant.storage() - e0))
    return drift


def _dissipation_residual(plant, c0, c1, steps=1000):
    """max over steps of |ΔL + Δt c1 (V^{n+½})²|, L = V + c0 W²/2, under the midpoint law."""
    lyap = lambda: plant.storage() + 0.5 * c0 * plant.base_position**2  # noqa: E731
    worst = 0.0
    for _ in range(steps):
        before, v_old = lyap(), plant.base_velocity
        plant.step_collocated(c0, c1, np.inf)
        v_mid = 0.5 * (v_old + plant.base_velocity)
        worst = max(worst, abs((lyap() - before) + plant.dt * c1 * v_mid**2))
    return worst


@pytest.mark.parametrize("base", ["free", "clamped"])
@pytest.mark.parametrize("velocity", ["zero", "paper_wt"])
def test_energy_conserved_without_force(paper_config_path, base, velocity):
    plant = EnergyScheme(_cfg(paper_config_path, f"sim.base={base}", f"initial.velocity={velocity}"))
    e0 = plant.storage()
    assert _energy_drift(plant) / e0 < 1e-12


def test_controlled_dissipation_identity(paper_config_path):
    """[V + c0 W²/2]^{n+1} − [·]^n = −Δt c1 (W_t^{n+½})² step by step."""
    cfg = _cfg(paper_config_path)
    plant = EnergyScheme(cfg)
    scale = plant.storage() + 0.5 * cfg.control.c0 * plant.base_position**2
    assert _dissipation_residual(plant, cfg.control.c0, cfg.control.c1) / scale < 1e-13


def test_external_force_power_identity(paper_config_path):
    """With a given force U held over the step: V^{n+1} − V^n = Δt U W_t^{n+½}."""
    plant = EnergyScheme(_cfg(paper_config_path))
    rng = np.random.default_rng(0)
    scale = plant.storage()
    for _ in range(300):
        u = rng.normal(scale=0.1)
        before, v_old = plant.storage(), plant.base_velocity
        plant.step(u)
        power = plant.dt * u * 0.5 * (v_old + plant.base_velocity)
        assert abs(plant.storage() - before - power) < 1e-13 * scale


SLENDER = ("model.eps=4.3e-6", "model.base_mass=1.3e-5", "time.dt=0.0117", "time.duration=12.0")


def _term_scale(plant):
    """Size of the terms V is summed from: at small ε, V = ½wᵀ(K1 − GᵀA⁻¹G)w cancels
    O(1) strain terms down to the shear energy, so round-off is relative to ½wᵀK1w."""
    m = plant.matrices
    return 0.5 * (plant.wt @ m.mass @ plant.wt + plant.w @ m.k1 @ plant.w)


def test_slender_large_step_accepted_and_conservative(paper_config_path):
    """ε = 4.3e-6 at Δt = 225 Δx√ε (a 1 kHz loop on the aluminium strip): no refusal, V exact."""
    cfg = _cfg(paper_config_path, *SLENDER, "sim.base=free")
    assert cfg.time.dt > 200 * cfg.grid.dx * np.sqrt(cfg.model.eps)
    plant = EnergyScheme(cfg)
    assert _energy_drift(plant) / _term_scale(plant) < 1e-12


def test_slender_large_step_dissipation_identity(paper_config_path):
    """The law's identity ΔL = −Δt c1 (V^{n+½})² at slender ε and large Δt, and L decays."""
    cfg = _cfg(paper_config_path, *SLENDER, "control.c0=2e-4", "control.c1=4e-4")
    c0 = cfg.control.c0
    plant = EnergyScheme(cfg)
    lyap = lambda: plant.storage() + 0.5 * c0 * plant.base_position**2  # noqa: E731
    initial, scale = lyap(), _term_scale(plant)
    assert _dissipation_residual(plant, c0, cfg.control.c1) / scale < 1e-12
    assert lyap() < 0.75 * initial  # the law dissipates (51 % left after 1 s at these gains)


def test_paper_scheme_keeps_its_bound(paper_config_path):
    from beamrig.errors import ConfigError

    with pytest.raises(ConfigError, match=r"time\.dt: .*paper scheme's stability bound"):
        config.load(paper_config_path, list(SLENDER))


def test_paper_plant_refuses_a_step_beyond_its_bound(paper_config_path):
    """An energy-scheme config (any Δt) handed to the paper plant (``plant --scheme paper``)."""
    from beamrig.errors import NumericsError
    from beamrig.model.simulation import make_plant

    cfg = _cfg(paper_config_path, "time.dt=0.05")
    make_plant(cfg).step(0.0)
    with pytest.raises(NumericsError, match=r"time\.dt: 0\.05 exceeds the paper scheme's"):
        make_plant(cfg, scheme="paper")


def test_live_step_is_accepted_for_a_slender_energy_config():
    """rig_config no longer refuses the loop period for energy-scheme configs (the strip at 1 kHz)."""
    from beamrig.rig.loop_config import rig_config

    strip = config.load("embedded:aluminium-strip")
    live = rig_config(strip)
    assert live.time.dt == pytest.approx(1e-3 / 0.0857181732, rel=1e-6)
    assert live.time.dt > 200 * live.grid.dx * np.sqrt(live.model.eps)


def test_eps_beyond_double_precision_is_one_error(paper_config_path):
    from beamrig.errors import NumericsError

    with pytest.raises(NumericsError, match=r"model\.eps: 1e-30 .* too extreme"):
        EnergyScheme(_cfg(paper_config_path, "model.eps=1e-30"))
