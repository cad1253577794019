"""The paper's numbers, and the two schemes agreeing under refinement."""

import numpy as np
import pytest

from beamrig import config
from beamrig.model.simulation import simulate


def test_paper_settling_time(paper_config_path):
    result = simulate(config.load(paper_config_path))
    assert result.scheme == "paper"
    assert result.settling_time == pytest.approx(6.42, abs=0.02)
    # passivity: V + c0 W²/2 decays by orders of magnitude
    assert result.lyapunov[-1] < 1e-4 * result.lyapunov[0]


def test_paper_wt_reading_is_slower(paper_config_path):
    """(45) taken as w_t: 8.09 s (docs/model-and-observer.md §1)."""
    result = simulate(config.load(paper_config_path, ["initial.velocity=paper_wt"]))
    assert result.settling_time == pytest.approx(8.09, abs=0.05)


def test_uncontrolled_runs_do_not_settle(paper_config_path):
    for base in ("free", "clamped"):
        result = simulate(config.load(paper_config_path, [f"sim.base={base}"]))
        assert np.isnan(result.settling_time)
        assert np.all(result.force == 0.0)
    clamped = simulate(config.load(paper_config_path, ["sim.base=clamped"]))
    assert np.all(clamped.base_position == 0.0)


def test_force_limit_saturates(paper_config_path):
    for scheme in ("paper", "energy"):
        result = simulate(config.load(paper_config_path,
                                      ["control.force_limit=0.05", f"sim.scheme={scheme}"]))
        assert np.max(np.abs(result.force)) == pytest.approx(0.05)


def test_schemes_converge_to_each_other(paper_config_path):
    """Paper FD vs energy-conserving elements, Δt/Δx fixed: observed order ≈ 1.

    The paper scheme's boundary rows are first-order accurate, so the gap
    halves with Δx (measured ratios 1.84, 1.92, 1.96 for k = 1→2→4→8).
    """
    gaps = []
    for k in (1, 2, 4):
        cfg = config.load(paper_config_path, [f"grid.dx={0.025 / k}", f"time.dt={0.01 / k}",
                                              "time.duration=2.0"])
        paper, energy = simulate(cfg, scheme="paper"), simulate(cfg, scheme="energy")
        diff = paper.w[::k, ::k] - energy.w[::k, ::k]
        gaps.append(np.sqrt(0.025) * np.linalg.norm(diff, axis=1).max())
    ratios = np.array(gaps[:-1]) / np.array(gaps[1:])
    assert np.all(ratios > 1.7), (gaps, ratios)
    assert gaps[-1] < 1e-3
