"""beamrig robustness: the JSON contract, and its stability boundary against the plant's eigenvalues."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import brentq

from beamrig import config
from beamrig.cli.main import main
from beamrig.model.modes import spectral_abscissa
from beamrig.study.robustness import boundaries, point_metrics

pytestmark = pytest.mark.long  # a study: out of the default run, in .ci/run's -m long

#: The paper beam under the collocated law with a little Kelvin–Voigt damping (so that the
#: high modes are clearly damped and the drive lag's boundary is the base mode's), long
#: enough that a slowly growing mode shows: 6000 steps a point.
LAG = ["sim.scheme=energy", "observer.enabled=false", "time.dt=0.025", "time.duration=150",
       "plant.damping.kelvin_voigt=0.002"]
POINT_KEYS = {"values", "settling_time_s", "max_abs_force", "energy_ratio", "stable", "spectral_abscissa"}


def test_the_bandwidth_boundary_of_the_runs_is_where_the_eigenvalues_cross_zero(capsys):
    args = ["robustness", "embedded:paper", *(x for s in LAG for x in ("--set", s)),
            "--vary", "plant.actuator.bandwidth_hz=0.075:0.105:4", "--json", "--workers", "2"]
    assert main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["keys"] == ["plant.actuator.bandwidth_hz"]
    assert all(POINT_KEYS <= set(p) for p in doc["points"])
    stable = [p["stable"] for p in doc["points"]]
    assert stable[0] is False and stable[-1] is True  # the grid brackets the boundary
    (change,) = doc["boundary"][0]["stability_changes"]
    cfg = config.load("embedded:paper", LAG)
    c = cfg.control

    def abscissa(bw: float) -> float:
        return spectral_abscissa(config.replaced(cfg, {"plant.actuator.bandwidth_hz": bw}), c.c0, c.c1)

    crossing = brentq(abscissa, 0.06, 0.12, xtol=1e-6)
    step = 0.01
    # the sampled runs (Δt = 0.025) agree with the continuous eigenvalues within one grid cell
    assert change[0] - step <= crossing <= change[1] + step, (change, crossing)
    for p in doc["points"]:  # the reported abscissa's sign says the same as the runs
        near = abs(p["values"]["plant.actuator.bandwidth_hz"] - crossing) < step
        assert (p["spectral_abscissa"] < 0) == p["stable"] or near


def test_a_diverging_point_is_unstable_not_an_error():
    cfg = config.load("embedded:paper", ["sim.scheme=energy", "observer.enabled=false", "time.duration=60",
                                         "plant.actuator.delay_s=0.3"])
    out = point_metrics(cfg)
    assert out["stable"] is False and out["spectral_abscissa"] > 0


def test_friction_has_no_spectral_abscissa_and_boundaries_find_both_changes():
    cfg = config.load("embedded:paper", ["sim.scheme=energy", "observer.enabled=false", "time.duration=3",
                                         "plant.friction.coulomb_N=0.001"])
    assert point_metrics(cfg)["spectral_abscissa"] is None
    rows = [{"values": {"k": v}, "stable": s, "settling_time_s": t}
            for v, s, t in ((1, True, 1.0), (2, True, 2.5), (3, False, None), (4, True, 1.0))]
    (b,) = boundaries(["k"], rows, 1.0)
    assert b["stability_changes"] == [[2, 3], [3, 4]] and b["unstable_at"] == [3]
    assert b["settling_2x_changes"] == [[1, 2], [3, 4]]


def test_an_unknown_key_is_a_bad_input(capsys):
    assert main(["robustness", "embedded:paper", "--vary", "plant.nope=1:2:2"]) == 2
    assert "plant.nope" in capsys.readouterr().err


@pytest.mark.parametrize("delay", [0.0, 0.02])
def test_modes_lists_the_plant_and_the_model(capsys, delay):
    args = ["modes", "embedded:paper", "--set", "sim.scheme=energy", "--set", "plant.tip_mass=0.02",
            "--set", f"plant.actuator.delay_s={delay}", "--json"]
    assert main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["clamped"][0] < doc["model_clamped"][0]  # the tip mass lowers the first mode
    assert doc["delay_model"] == "Pade [4/4]"
    states = 2 * 41 + (4 if delay else 0)  # w, w_t (base free) + the Padé states
    assert len(doc["closed_loop"]) == states
    assert np.isclose(doc["model_clamped"][0], 1.44217734, rtol=1e-6)


def test_two_keys_draw_the_map(capsys, tmp_path):
    args = ["robustness", "embedded:paper", "--set", "sim.scheme=energy", "--set", "observer.enabled=false",
            "--set", "time.duration=2", "--vary", "plant.actuator.bandwidth_hz=1,10",
            "--vary", "plant.friction.coulomb_N=0,0.001", "--plot", str(tmp_path), "--workers", "2"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "plant.friction.coulomb_N (plant.actuator.bandwidth_hz=1)" in out
    assert (tmp_path / "robustness-map.png").stat().st_size > 0
    assert (tmp_path / "sweep-settling_time_s.png").stat().st_size > 0
