"""Issue 22 item 2: a number a person types is in SI where the config has model.physical.

``time.dt_s``, ``time.duration_s``, ``initial.tip_deflection_m``, ``rig.travel_limit_m``,
``rig.slew_limit_N_per_s`` (and ``rig.speed_limit_m_per_s``): exactly one form per key, the
model-unit one derived from it; the SI limits keep their meaning when the beam changes.
"""

from __future__ import annotations

import json

import pytest

from beamrig import config
from beamrig.cli.main import main
from beamrig.errors import ConfigError
from beamrig.units import TIP_SHAPE

from .conftest import CONFIGS

SI_CONFIGS = ("bench.yaml", "aluminium-strip.yaml")


@pytest.mark.parametrize("name", SI_CONFIGS)
def test_the_bench_configs_are_written_in_si(name):
    raw = config.read_raw(CONFIGS / name)
    assert {"dt_s", "duration_s"} == set(raw["time"]) and "tip_deflection_m" in raw["initial"]
    assert {"travel_limit_m", "slew_limit_N_per_s", "speed_limit_m_per_s"} <= set(raw["rig"])
    assert not {"travel_limit", "slew_limit"} & set(raw["rig"]) and "shape_amplitude" not in raw["initial"]
    cfg = config.load(CONFIGS / name)
    scale = cfg.scaling
    assert scale.time_to_si(cfg.time.dt) == pytest.approx(raw["time"]["dt_s"])
    assert scale.length_to_si(cfg.rig.travel_limit) == pytest.approx(raw["rig"]["travel_limit_m"])
    slew = float(raw["rig"]["slew_limit_N_per_s"])  # YAML 1.1 reads 1.5e4 as text
    assert scale.force_rate_to_si(cfg.rig.slew_limit) == pytest.approx(slew)
    tip = scale.length_to_si(cfg.initial.shape_amplitude * TIP_SHAPE)  # w(0,0) of paper (44)
    assert tip == pytest.approx(raw["initial"]["tip_deflection_m"])


@pytest.mark.parametrize("sets, match", [
    (["time.dt=0.01"], r"time\.dt_s: give either time\.dt \(model units\) or time\.dt_s \(SI\), not both"),
    (["rig.travel_limit=0.1"], r"rig\.travel_limit_m: give either"),
    (["initial.shape_amplitude=0.1"], r"initial\.tip_deflection_m: give either"),
    (["rig.slew_limit_N_per_s=-1"], r"rig\.slew_limit_N_per_s: must be > 0"),
    (["time.dt_s=0"], r"time\.dt_s: must be > 0"),
])
def test_both_forms_or_a_bad_value_is_an_error_naming_the_key(sets, match):
    raw = config.read_raw(CONFIGS / "bench.yaml")
    for item in sets:  # into the tree itself: --set would replace the other form
        key, value = item.split("=")
        section, name = key.split(".")
        raw[section][name] = float(value)
    with pytest.raises(ConfigError, match=match):
        config.from_dict(raw)


@pytest.mark.parametrize("key", ["time.dt_s", "time.duration_s", "initial.tip_deflection_m",
                                 "rig.travel_limit_m", "rig.slew_limit_N_per_s"])
def test_an_si_form_needs_model_physical(key):
    with pytest.raises(ConfigError, match=rf"{key.replace('.', '[.]')}: an SI value needs model\.physical"):
        config.load(CONFIGS / "paper.yaml", [f"{key}=0.5"])


def test_missing_in_both_forms_names_both():
    raw = config.read_raw(CONFIGS / "bench.yaml")
    del raw["time"]["dt_s"]
    with pytest.raises(ConfigError, match=r"time\.dt: missing \(or give time\.dt_s"):
        config.from_dict(raw)


def test_set_replaces_the_other_form():
    cfg = config.load(CONFIGS / "bench.yaml", ["time.duration=1.0", "rig.travel_limit=0.1"])
    assert cfg.time.duration == 1.0 and cfg.time.duration_s is None
    assert cfg.rig.travel_limit == 0.1 and cfg.rig.travel_limit_m is None


@pytest.mark.parametrize("sets", [["rig.travel_limit=0.4", "rig.travel_limit_m=0.05"],
                                  ["rig.travel_limit_m=0.05", "rig.travel_limit=0.4"]])
def test_both_forms_in_one_set_list_are_an_error_not_the_last_one_wins(sets):
    """0.4 model units (0.2 m) or 0.05 m, depending on the order, before."""
    with pytest.raises(ConfigError, match=r"rig\.travel_limit_m: --set gives both rig\.travel_limit \(model "
                                          r"units\) and rig\.travel_limit_m \(SI\)"):
        config.load(CONFIGS / "bench.yaml", sets)


def test_si_limits_keep_their_meaning_when_the_beam_changes():
    """identify --write-config changes EI and κGA: the SI limits stay, the model units follow."""
    cfg = config.load(CONFIGS / "bench.yaml")
    stiffer = config.replaced(cfg, {"model.physical.EI": 4.0, "model.physical.kappa_G_A": 80.0})
    before, after = cfg.scaling, stiffer.scaling
    assert stiffer.rig.slew_limit != cfg.rig.slew_limit
    assert after.force_rate_to_si(stiffer.rig.slew_limit) == pytest.approx(2.0e4)
    assert before.force_rate_to_si(cfg.rig.slew_limit) == pytest.approx(2.0e4)
    assert after.length_to_si(stiffer.rig.travel_limit) == pytest.approx(0.1)
    assert after.time_to_si(stiffer.time.dt) == pytest.approx(1e-3)
    # the tree keeps the form given, so a logged config rebuilds the same
    tree = config.to_tree(stiffer)
    assert "dt" not in tree["time"] and tree["time"]["dt_s"] == 0.001
    assert "travel_limit" not in tree["rig"] and config.from_dict(tree) == stiffer


def test_dropping_model_physical_keeps_the_values_in_model_units():
    cfg = config.load(CONFIGS / "bench.yaml")
    plain = config.replaced(cfg, {"model.eps": cfg.model.eps, "model.base_mass": cfg.model.base_mass})
    assert plain.model.physical is None and plain.time.dt == pytest.approx(cfg.time.dt)
    assert plain.rig.travel_limit == pytest.approx(cfg.rig.travel_limit) and plain.rig.travel_limit_m is None


def test_summaries_show_both_forms(capsys):
    assert main(["simulate", str(CONFIGS / "aluminium-strip.yaml"), "--set", "time.duration_s=0.05", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dt_s"] == pytest.approx(1e-3) and out["duration_s"] == pytest.approx(0.05)
    assert out["travel_limit_m"] == pytest.approx(0.05) and out["travel_limit"] == pytest.approx(0.1)
    assert out["slew_limit_N_per_s"] == pytest.approx(1.5e4) and out["speed_limit_m_per_s"] == 0.25
    assert out["tip_deflection_m"] == pytest.approx(-0.00476)
    assert out["shape_amplitude"] == pytest.approx(0.01, rel=1e-3)


UNSET_LIMITS = ["rig.travel_limit_m=null", "rig.slew_limit_N_per_s=null"]


def test_a_physical_config_without_its_limits_takes_the_si_defaults():
    """The model-unit defaults (0.5, 1e3) would mean 0.25 m and 4e5 N/s on bench.yaml's beam,
    and something else after identify changes EI: a physical config takes 0.02 m, 1e4 N/s."""
    cfg = config.load(CONFIGS / "bench.yaml", UNSET_LIMITS)
    scale = cfg.scaling
    assert scale.length_to_si(cfg.rig.travel_limit) == pytest.approx(config.LIMIT_DEFAULTS["rig.travel_limit"][1])
    assert scale.force_rate_to_si(cfg.rig.slew_limit) == pytest.approx(1.0e4)
    assert cfg.si_defaults == ("rig.travel_limit_m", "rig.slew_limit_N_per_s")
    stiffer = config.load(CONFIGS / "bench.yaml", [*UNSET_LIMITS, "model.physical.EI=2.0"])
    assert stiffer.scaling.length_to_si(stiffer.rig.travel_limit) == pytest.approx(0.02)
    lines = config.si_default_warnings(cfg)
    assert len(lines) == 2 and lines[0].startswith("rig.travel_limit_m: not given") and "0.02 m" in lines[0]
    # the loop's config (rate, Δt) keeps the record; giving the key ends it
    from beamrig.rig.loop_config import rig_config
    assert rig_config(cfg, 500.0).si_defaults == cfg.si_defaults
    assert config.replaced(cfg, {"rig.travel_limit_m": 0.05}).si_defaults == ("rig.slew_limit_N_per_s",)
    assert config.load(CONFIGS / "bench.yaml").si_defaults == ()


def test_a_model_unit_config_keeps_the_model_unit_defaults():
    cfg = config.load(CONFIGS / "paper-observer.yaml")
    assert (cfg.rig.travel_limit, cfg.rig.slew_limit, cfg.si_defaults) == (0.5, 1.0e3, ())


@pytest.mark.parametrize("command", ["control", "plant"])
def test_a_hardware_bus_refuses_a_default_safety_limit(command, capsys):
    """Before the bus is opened (can0 does not exist here): exit 2 naming the keys."""
    no_log = ["--no-log"] if command == "control" else []  # (plant has no log)
    code = main([command, "--bus", "can0", "--config", str(CONFIGS / "bench.yaml"),
                 *[arg for s in UNSET_LIMITS for arg in ("--set", s)], *no_log])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "rig.travel_limit_m: not given" in err and "rig.slew_limit_N_per_s" in err and "hardware bus" in err
