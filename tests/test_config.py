"""Every bad config is an error that names its key."""

import copy

import pytest
import yaml

from beamrig import config
from beamrig.errors import ConfigError


@pytest.fixture
def raw(paper_config_path):
    return yaml.safe_load(paper_config_path.read_text())


def test_paper_config_loads(paper_config_path):
    cfg = config.load(paper_config_path)
    assert (cfg.model.eps, cfg.model.base_mass, cfg.nodes, cfg.steps) == (1.0, 0.05, 41, 1000)
    with pytest.raises(AttributeError):
        cfg.grid.dx = 0.1  # frozen


def test_embedded_config_matches_file(paper_config_path):
    assert config.load("embedded:paper") == config.load(paper_config_path)


@pytest.mark.parametrize("override, key", [
    ("control.gain=1", "control.gain"),
    ("extra.thing=1", "extra"),
    ("grid.dx=-0.1", "grid.dx"),
    ("grid.dx=0.03", "grid.dx"),
    ("time.dt=0", "time.dt"),
    ("time.dt=0.026", "time.dt"),
    ("time.duration=-1", "time.duration"),
    ("control.c0=0", "control.c0"),
    ("control.c1=abc", "control.c1"),
    ("control.force_limit=-1", "control.force_limit"),
    ("observer.c0_tilde=0", "observer.c0_tilde"),
    ("observer.variant=other", "observer.variant"),
    ("observer.enabled=3", "observer.enabled"),
    ("initial.velocity=fast", "initial.velocity"),
    ("sim.scheme=rk4", "sim.scheme"),
    ("sim.base=floating", "sim.base"),
    ("model.eps=-1", "model.eps"),
    ("model.base_mass=0", "model.base_mass"),
])
def test_bad_value_names_key(paper_config_path, override, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        config.load(paper_config_path, [override])


def test_cfl_message_gives_bound(paper_config_path):
    with pytest.raises(ConfigError, match=r"time\.dt: 0\.03 exceeds .* = 0\.025"):
        config.load(paper_config_path, ["time.dt=0.03"])


@pytest.mark.parametrize("section, key", [("grid", "dx"), ("control", "c1"), ("initial", "velocity"),
                                          ("sim", "scheme"), ("observer", "c0_tilde")])
def test_missing_key_is_named(raw, section, key):
    del raw[section][key]
    with pytest.raises(ConfigError, match=rf"{section}\.{key}: missing"):
        config.from_dict(raw)


def test_missing_section_is_named(raw):
    del raw["time"]
    with pytest.raises(ConfigError, match=r"^time: missing"):
        config.from_dict(raw)


def test_physical_block_gives_eps_and_mass(raw):
    data = copy.deepcopy(raw)
    data["model"] = {"physical": {"length": 0.5, "rho_A": 0.4, "kappa_G_A": 200.0, "EI": 25.0,
                                  "base_mass": 0.8}}
    cfg = config.from_dict(data)
    assert cfg.model.eps == pytest.approx(25.0 / (200.0 * 0.25))
    assert cfg.model.base_mass == pytest.approx(cfg.model.eps * 0.8 / (0.4 * 0.5))
    data["model"]["eps"] = 1.0
    with pytest.raises(ConfigError, match="model: give either"):
        config.from_dict(data)


def test_physical_block_rejects_bad_value(raw):
    raw["model"] = {"physical": {"length": 0.5, "rho_A": 0.4, "kappa_G_A": 2.0e5, "EI": -1.0,
                                 "base_mass": 0.8}}
    with pytest.raises(ConfigError, match=r"model\.(physical\.EI|eps)"):
        config.from_dict(raw)


def test_set_override_parses_yaml(paper_config_path):
    cfg = config.load(paper_config_path, ["control.c1=2.5", "sim.scheme=energy", "observer.enabled=true"])
    assert (cfg.control.c1, cfg.sim.scheme, cfg.observer.enabled) == (2.5, "energy", True)


def test_set_override_needs_equals(paper_config_path):
    with pytest.raises(ConfigError, match="expected key.path=value"):
        config.load(paper_config_path, ["control.c1"])


def test_unreadable_and_invalid_yaml(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        config.load(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("model: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        config.load(bad)
    with pytest.raises(ConfigError, match="no such embedded config"):
        config.load("embedded:nope")
