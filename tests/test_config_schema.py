"""``beamrig config schema|show``, ``config_version`` and the migration of older configs."""

from __future__ import annotations

import json

import jsonschema
import pytest

from beamrig import config, config_version
from beamrig.cli.main import main
from beamrig.config_schema import json_schema, resolved
from beamrig.errors import ConfigError
from beamrig.log.schema import CONFIG_JSONSCHEMA, TOPIC_ID, TOPICS

from .conftest import CONFIGS


def _validator():
    schema = json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def _leaves(schema: dict, key: str = ""):
    for name, prop in schema.get("properties", {}).items():
        full = f"{key}.{name}" if key else name
        objects = [a for a in prop.get("anyOf", [prop]) if a.get("type") == "object"]
        if objects:
            yield from _leaves(objects[0], full)
        else:
            yield full, prop


@pytest.mark.parametrize("name", config.embedded_names())
def test_every_shipped_config_validates_as_written_and_as_logged(name):
    validator = _validator()
    raw = config.read_raw(CONFIGS / f"{name}.yaml")
    assert raw["config_version"] == config_version.CONFIG_VERSION
    validator.validate(raw)
    validator.validate(json.loads(json.dumps(config.load(f"embedded:{name}").to_dict())))


def test_every_leaf_has_a_type_a_description_and_numbers_a_unit():
    leaves = dict(_leaves(json_schema()))
    assert len(leaves) > 60
    for key, prop in leaves.items():
        assert prop.get("description"), key
        assert {"type", "enum", "anyOf"} & set(prop), key
    units = {k: p.get("x-unit") for k, p in leaves.items()}
    assert units["rig.rate_hz"] == "Hz" and units["rig.spin_us"] == "µs"
    assert units["model.physical.EI"] == "N m²" and units["control.physical.force_limit_N"] == "N"
    assert units["grid.dx"] == "model" and units["plant.sensor.noise.phi0"] == "rad"
    assert leaves["rig.rate_hz"]["default"] == 1000.0
    assert "grid" in json_schema()["required"] and "rig" not in json_schema()["required"]


@pytest.mark.parametrize("key, value", [
    ("rig.rate_hz", -5.0), ("rig.realtime_priority", 0), ("rig.cpu", 5000),
    ("observer.kind", "kalman"), ("rig.collect_window", 1.5), ("rig.lockstep", "yes"),
    ("rig.no_such_key", 1), ("config_version", 99)])
def test_the_schema_and_the_loader_refuse_the_same_bad_values(key, value):
    raw = config.read_raw(CONFIGS / "paper.yaml")
    config.apply_overrides(raw, [f"{key}={json.dumps(value)}"])
    assert not _validator().is_valid(raw)
    with pytest.raises(ConfigError, match=key.split(".")[0]):
        config.from_dict(raw)


def test_the_config_channel_of_a_log_uses_the_generated_schema():
    """log/ ships the generated text (it does not import the config): kept equal here."""
    assert CONFIG_JSONSCHEMA == json_schema()
    assert json.loads(TOPICS[TOPIC_ID["/config"]].schema) == json_schema()


def test_config_schema_prints_the_schema(capsys):
    assert main(["config", "schema"]) == 0
    assert json.loads(capsys.readouterr().out) == json_schema()


def test_config_show_prints_every_key_with_value_unit_and_source(capsys):
    assert main(["config", "show", "embedded:aluminium-strip", "--set", "rig.rate_hz=500"]) == 0
    lines = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()}
    assert len(lines) == len(resolved(config.load("embedded:aluminium-strip")))
    assert "500 [Hz]" in lines["rig.rate_hz"] and "default 1000" in lines["rig.rate_hz"]
    assert "[µs]" in lines["rig.spin_us"] and "(default)" in lines["rig.spin_us"]
    assert "derived from model.physical" in lines["model.eps"]
    assert "[N m²]" in lines["model.physical.EI"]
    assert main(["config", "show", "embedded:paper", "--json", "--set", "control.c1=2.5"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["control"]["c1"] == 2.5 and shown["config_version"] == config_version.CONFIG_VERSION
    assert main(["config", "show", "embedded:paper", "--set", "rig.rate_hz=-1"]) == 2
    assert "rig.rate_hz" in capsys.readouterr().err


def test_a_config_without_a_version_is_version_1_and_a_newer_one_is_refused():
    raw = config.read_raw(CONFIGS / "paper.yaml")
    del raw["config_version"]
    assert config.from_dict(raw).config_version == config_version.CONFIG_VERSION
    raw["config_version"] = config_version.CONFIG_VERSION + 1
    with pytest.raises(ConfigError, match="config_version.*newer beamrig"):
        config.from_dict(raw)


@pytest.fixture
def a_rename(monkeypatch):
    """This beamrig as if version 2 renamed rig.collect_fraction to rig.collect_window."""
    monkeypatch.setattr(config_version, "CONFIG_VERSION", 2)
    monkeypatch.setattr(config_version, "RENAMES", {1: (("rig.collect_fraction", "rig.collect_window"),)})


def test_an_older_config_is_migrated_through_the_rename_table(a_rename):
    raw = config.read_raw(CONFIGS / "paper.yaml")
    raw["rig"] = {"collect_fraction": 0.4}
    tree, applied = config_version.migrate(raw)
    assert tree["rig"] == {"collect_window": 0.4} and tree["config_version"] == 2
    assert applied == ["rig.collect_fraction → rig.collect_window (config_version 1 → 2)"]
    assert raw["rig"] == {"collect_fraction": 0.4}  # the caller's tree is not edited
    raw["rig"]["collect_window"] = 0.5  # both names: which one is meant?
    with pytest.raises(ConfigError, match="given twice"):
        config_version.migrate(raw)


def test_an_older_logs_config_is_migrated_so_replay_is_still_exact(a_rename, tmp_path):
    from beamrig.offline import simulate_configured
    from beamrig.offline.log import write_simulation_log
    from beamrig.replay import replay
    from tests.log.tamper import tampered

    cfg = config.load(CONFIGS / "paper-observer.yaml", ["time.duration=0.5"])
    write_simulation_log(simulate_configured(cfg), tmp_path / "new.mcap")

    def as_version_1(tree: dict) -> None:  # the log as the older beamrig wrote it
        tree["config_version"] = 1
        tree["rig"]["collect_fraction"] = tree["rig"].pop("collect_window")

    old = tampered(tmp_path / "new.mcap", tmp_path / "old.mcap", as_version_1)
    result = replay(old)
    assert result.consistent and result.max_abs_command_diff == 0.0
