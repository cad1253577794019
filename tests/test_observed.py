"""Observer-based offline runs: the paper's observer scenario, noise and quantisation."""

import json

import numpy as np
import pytest

from beamrig import config
from beamrig.cli.main import main
from beamrig.model.simulation import simulate
from beamrig.offline.observed import simulate_observed
from tests.conftest import CONFIGS

OBSERVER_CFG = CONFIGS / "paper-observer.yaml"


@pytest.fixture(scope="module")
def runs():
    return {variant: simulate_observed(config.load(OBSERVER_CFG, [f"observer.variant={variant}"]))
            for variant in ("complete", "paper")}


def test_plant_trajectory_identical_to_collocated_law(runs):
    """ŵ(1) ≡ W: the observer-based law feeds back the collocated law's signals."""
    collocated = simulate(config.load(OBSERVER_CFG, ["observer.enabled=false"]))
    for result in runs.values():
        np.testing.assert_allclose(result.force, collocated.force, rtol=0, atol=1e-14)
        assert result.settling_time == pytest.approx(6.42, abs=0.02)


def test_observer_error_settling_times(runs):
    """4.89 s complete, 5.40 s paper (25); an independent implementation gave 4.90 and 5.41
    (docs/model-and-observer.md §3)."""
    complete, paper = runs["complete"].extra, runs["paper"].extra
    assert complete["observer_error_settling_time_s"] == pytest.approx(4.90, abs=0.05)
    assert paper["observer_error_settling_time_s"] == pytest.approx(5.41, abs=0.05)
    assert complete["observer_error_final"] < 1e-3 * complete["observer_error_initial"]
    assert 5.8 <= complete["estimate_settling_time_s"] <= 6.1


def test_noise_degrades_the_estimate_monotonically():
    finals = []
    for sigma in (0.0, 1e-4, 1e-3):
        cfg = config.load(OBSERVER_CFG, [f"observer.noise.w0={sigma}", f"observer.noise.phi0={sigma}",
                                         f"observer.noise.W={sigma}"])
        result = simulate_observed(cfg)
        assert np.isfinite(result.w).all()
        finals.append(result.extra["observer_error_final"])
    assert finals[0] < finals[1] < finals[2]


def test_quantisation_changes_the_force_by_a_bounded_amount():
    exact = simulate_observed(config.load(OBSERVER_CFG))
    step = 1e-6  # the protocol's µm / µrad resolution
    quantised = simulate_observed(config.load(OBSERVER_CFG, [f"observer.quantisation.w0={step}",
                                                             f"observer.quantisation.phi0={step}",
                                                             f"observer.quantisation.W={step}"]))
    diff = np.abs(quantised.force - exact.force).max()
    assert 0 < diff < 1e-3
    assert quantised.settling_time == pytest.approx(exact.settling_time, abs=0.02)


def test_simulate_json_has_observer_keys(capsys):
    assert main(["simulate", str(OBSERVER_CFG), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["observer_variant"] == "complete"
    assert data["observer_error_settling_time_s"] == pytest.approx(4.90, abs=0.05)
    assert data["observer_error_final"] < 1e-3


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_plot_writes_the_papers_figures(capsys, tmp_path):
    assert main(["simulate", str(OBSERVER_CFG), "--json", "--set", "time.duration=2",
                 "--plot", str(tmp_path)]) == 0
    names = {p.split("/")[-1] for p in json.loads(capsys.readouterr().out)["figures"]}
    for fig in ("fig3_kernel_p_x0.png", "fig4_kernel_py_x0.png", "fig07_initial_conditions.png",
                "fig08_surface_uncontrolled.png", "fig09_tip_uncontrolled.png",
                "fig10_surface_controlled.png", "fig11_tip_and_control.png",
                "fig12_surface_observer.png", "fig13_norms.png", "fig14_observer_error.png",
                "fig15_snapshots_uncontrolled.png", "fig16_snapshots_controlled.png"):
        assert fig in names
