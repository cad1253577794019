"""control.physical: SI gains, exactly one form, converted in one place (units.Scaling)."""

import json

import pytest

from beamrig import config
from beamrig.cli.main import main
from beamrig.errors import ConfigError
from beamrig.units import Scaling

SI = "control={physical: {stiffness_N_per_m: 80.0, damping_Ns_per_m: 5.0, force_limit_N: 20.0}}"


def test_si_gains_convert_with_the_beam_units():
    cfg = config.load("embedded:bench", [SI])
    p = cfg.model.physical
    time_unit = p.length**2 * (p.rho_A / p.EI) ** 0.5
    # U_SI = κGA·U; W_SI = L·W; W_t,SI = (L/T)·W_t  ⇒  k = c0 κGA/L, b = c1 κGA T/L
    assert cfg.control.c0 == pytest.approx(80.0 * p.length / p.kappa_G_A, rel=1e-14)
    assert cfg.control.c1 == pytest.approx(5.0 * p.length / (p.kappa_G_A * time_unit), rel=1e-14)
    assert cfg.control.force_limit == pytest.approx(20.0 / p.kappa_G_A, rel=1e-14)
    summary = Scaling.gains_summary(cfg)
    assert summary["stiffness_N_per_m"] == pytest.approx(80.0, rel=1e-14)
    assert summary["damping_Ns_per_m"] == pytest.approx(5.0, rel=1e-14)


def test_si_gains_survive_round_trips():
    cfg = config.load("embedded:bench", [SI])
    assert config.from_dict(config.to_tree(cfg)) == cfg
    for drop in ({"model.physical": None}, {"model.eps": 0.3}):  # the units go: same law, model units
        plain = config.replaced(cfg, drop).control
        assert plain.physical is None and (plain.c0, plain.c1) == (cfg.control.c0, cfg.control.c1)
    assert config.replaced(cfg, {"rig.rate_hz": 500.0}).control == cfg.control
    model_units = config.replaced(cfg, {"control.c0": 2.0})  # model-unit gain replaces the SI block
    assert model_units.control.physical is None and model_units.control.c0 == 2.0
    assert model_units.control.c1 == cfg.control.c1


@pytest.mark.parametrize("path, overrides, match", [
    ("embedded:bench", ["control.c0=1.0"],
     r"control: give either c0/c1/force_limit or physical, not both \(got physical and c0\)"),
    ("embedded:paper", ["control.physical={stiffness_N_per_m: 1, damping_Ns_per_m: 1, force_limit_N: 1}"],
     r"control: give either c0/c1/force_limit or physical, not both"),
    ("embedded:paper", [SI], r"control\.physical: SI gains need model\.physical"),
    ("embedded:bench", ["control={c0: 1.0, force_limit: 1.0}"], r"control\.c1: missing"),
    ("embedded:bench", ["control={physical: {stiffness_N_per_m: 0, damping_Ns_per_m: 5.0, force_limit_N: 1}}"],
     r"control\.physical\.stiffness_N_per_m: must be > 0"),
    ("embedded:bench", ["control={physical: {stiffness_N_per_m: 1, force_limit_N: 1}}"],
     r"control\.physical\.damping_Ns_per_m: missing"),
])
def test_bad_gains_name_the_key(path, overrides, match):
    with pytest.raises(ConfigError, match=match):
        config.load(path, overrides)


def test_simulate_summary_shows_both_forms(capsys):
    assert main(["simulate", "embedded:bench", "--set", SI, "--set", "time.duration=1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["stiffness_N_per_m"] == pytest.approx(80.0)
    assert data["c0"] == pytest.approx(80.0 * 0.5 / 40.0)


def test_both_forms_is_one_error_line(capsys):
    code = main(["simulate", "embedded:bench", "--set", "control.c1=1"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("error: ")


def test_derived_gains_belong_to_their_model():
    """Rebuilding a config on another beam converts the same SI gains again, leaving the first alone."""
    import dataclasses

    cfg = config.load("embedded:aluminium-strip")
    longer = dataclasses.replace(cfg, model=config.replaced(cfg, {"model.physical.length": 0.6}).model)
    assert longer.control.c0 != cfg.control.c0
    assert cfg.control.c0 == pytest.approx(970.2 * 0.5 / 1.3e6, rel=1e-12)
