"""beamrig identify on simulated tap-test and chirp logs with known ε, damping and noise."""

from __future__ import annotations

import contextlib
import io
import json
import threading

import pytest
import yaml

from beamrig import config
from beamrig.cli.main import main
from beamrig.identify import identify
from beamrig.model.modes import clamped_frequencies
from beamrig.protocol.bus import open_bus
from beamrig.rig.plant_node import PlantNode
from tests.identify.simulated import chirp_test, tap_test
from tests.rig.live import unique_bus

ZETAS = [0.01, 0.006, 0.004, 0.003]


def _bench(*sets):
    return config.load("embedded:bench", list(sets))


def _true_hz(cfg, count=4):
    scale = cfg.scaling
    return [scale.frequency_to_hz(w) for w in clamped_frequencies(cfg.model.eps, 0.0, 161)[:count]]


def _check(result, cfg, eps, zetas=4):
    s = result.summary()
    f1 = _true_hz(cfg)[0]
    assert abs(s["modes"][0]["hz"] / f1 - 1) < 0.005
    assert abs(s["eps"] / eps - 1) < 0.02
    for mode, zeta in zip(s["modes"][:zetas], ZETAS):
        assert abs(mode["zeta"] / zeta - 1) < 0.2
    return s


def test_a_tap_test_recovers_f1_eps_and_zeta(tmp_path):
    cfg = _bench()
    tap_test(tmp_path / "tap.mcap", cfg, zetas=ZETAS, seconds=12.0)
    s = _check(identify(tmp_path / "tap.mcap"), cfg, 0.2)
    assert len(s["modes"]) == 4 and s["base_mass"] is None  # no chirp: no mass
    assert abs(s["time_unit_s"] / cfg.scaling.time_s - 1) < 0.01
    assert abs(s["physical"]["EI"] / 2.0 - 1) < 0.02 and abs(s["physical"]["kappa_G_A"] / 40.0 - 1) < 0.04


def test_a_tap_test_without_physical_units_gives_the_nondimensional_parameters(tmp_path):
    # ε = 0.5, m = 0.1, no model.physical: the log is in model units, one time unit = 1 s
    cfg = config.load("embedded:paper", ["model.eps=0.5", "model.base_mass=0.1", "rig.rate_hz=100"])
    tap_test(tmp_path / "tap.mcap", cfg, zetas=ZETAS, seconds=120.0)
    s = _check(identify(tmp_path / "tap.mcap"), cfg, 0.5)
    assert abs(s["time_unit_s"] - 1.0) < 0.01 and "physical" not in s


def test_a_chirp_recovers_the_modes_eps_and_the_carriage_mass(tmp_path):
    cfg = _bench()
    chirp_test(tmp_path / "chirp.mcap", cfg, "chirp:1:60:8:0.5", zetas=ZETAS, seconds=18.0)
    # ζ of the modes well below the hold (41 Hz here: ten times f1); modes 3 and 4 share
    # their motion with the held base, whose damper damps them too: the held system's own
    # ζ3, ζ4 are 0.00519, 0.00424 for 0.004, 0.003 (its eigenvalues), identify gives 0.0053, 0.0046
    s = _check(identify(tmp_path / "chirp.mcap"), cfg, 0.2, zetas=2)
    assert abs(s["physical"]["base_mass"] / 0.5 - 1) < 0.05  # kg
    assert abs(s["base_mass"] / cfg.model.base_mass - 1) < 0.05  # model units
    assert s["frf_residual"] < 0.1


def test_the_cli_json_and_the_config_block(tmp_path, capsys):
    cfg = _bench()
    log, out = tmp_path / "tap.mcap", tmp_path / "beam.yaml"
    tap_test(log, cfg, zetas=ZETAS, seconds=10.0)
    assert main(["identify", str(log), "--json", "--write-config", str(out),
                 "--base-config", "embedded:bench"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {"modes", "eps", "time_unit_s", "base_mass", "residual", "segment", "parameters"} <= set(doc)
    assert set(doc["modes"][0]) >= {"hz", "zeta", "hz_std", "zeta_std", "model_hz", "model"}
    # a tap test does not determine the carriage mass: --base-config's is written, and says so
    assert doc["parameters"]["base_mass"]["determined"] is False
    assert doc["parameters"]["eps"]["determined"] is True  # ε = 0.2: the ratios fix it
    text = out.read_text()
    assert "# base_mass: from --base-config embedded:bench (not determined: no chirp" in text
    block = yaml.safe_load(text)
    assert set(block) == {"model"}
    assert block["model"]["physical"]["base_mass"] == cfg.model.physical.base_mass
    rebuilt = config.replaced(cfg, {"model.physical": block["model"]["physical"]})
    assert abs(rebuilt.model.eps / 0.2 - 1) < 0.02
    assert main(["identify", str(log), "--write-config", str(out)]) == 2  # never overwritten
    assert "exists" in capsys.readouterr().err
    assert main(["identify", str(log), "--write-config", str(out), "--force"]) == 0


def test_a_log_without_a_free_decay_is_one_error_line(tmp_path, capsys):
    bad = tmp_path / "not.mcap"
    bad.write_bytes(b"not a log")
    assert main(["identify", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1


#: the simulated beam starts deflected and swings while the loop arms (force zero, the stage
#: free): over bench.yaml's 0.2 s of arming it pushes the stage 5.3 mm, past its 5 mm start
#: window; on the bench the beam rests while arming, so the test arms for 50 ms, as before
LIVE = ["rig.rate_hz=200", "rig.realtime_priority=null", "rig.cpu=null", "rig.lock_memory=false",
        "rig.lockstep=true", "rig.collect_window=0.9", "rig.arming_s=0.05"]


def _live_run(tmp_path, excite: str, duration: str, *sets: str):
    """``beamrig control --excite`` against the simulated plant over a virtual bus (lockstep)."""
    sets = [*LIVE, *sets]
    bus, log = unique_bus(), tmp_path / "run.mcap"
    with open_bus(bus) as plant_bus:
        plant = PlantNode(_bench(*sets), plant_bus)
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        out = io.StringIO()
        try:
            with contextlib.redirect_stdout(out):
                status = main(["control", "--bus", bus, "--config", "embedded:bench",
                               *(a for s in sets for a in ("--set", s)), "--excite", excite,
                               "--set", "rig.max_missed_fraction=0.5",  # not a timing test
                               "--duration", duration, "--log", str(log), "--json"])
        finally:
            plant.stop()
            thread.join(5.0)
    summary = json.loads(out.getvalue())
    assert status == 0 and summary["fault"] is None and summary["excitation"] == excite
    return identify(log).summary()


@pytest.mark.slow
def test_control_excite_hold_against_the_simulated_plant_is_identified(tmp_path):
    s = _live_run(tmp_path, "hold", "4")
    assert s["excitation"] == "hold"
    # the plant is undamped; its midpoint step at 200 Hz and the hold lower f1 by < 1.5 %
    assert abs(s["modes"][0]["hz"] / _true_hz(_bench())[0] - 1) < 0.015


@pytest.mark.slow
def test_control_excite_chirp_against_the_simulated_plant_gives_the_carriage_mass(tmp_path):
    s = _live_run(tmp_path, "chirp:1:20:4:0.5", "8", "initial.shape_amplitude=0.0")
    assert abs(s["modes"][0]["hz"] / _true_hz(_bench())[0] - 1) < 0.015
    assert abs(s["physical"]["base_mass"] / 0.5 - 1) < 0.05  # measured 1.1 %
