"""Every bad config is an error that names its key."""

import copy
import dataclasses
import typing
from pathlib import Path

import pytest
import yaml

from beamrig import config
from beamrig.errors import ConfigError

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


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


def test_resolved_gives_a_derived_key_and_names_one_that_is_absent(paper_config_path):
    # typed code reads time.dt, model.eps … (typed X | None: another form may give them)
    # through config.resolved: a validated config has them; a None names its key
    cfg = config.load(paper_config_path)
    assert config.resolved(cfg.time.dt, "time.dt") == cfg.time.dt
    with pytest.raises(ConfigError, match=r"^model\.eps: missing") as caught:
        config.resolved(None, "model.eps")
    assert caught.value.key == "model.eps"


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


# ---------------------------------------------------------------- hostile input (issue 10)

def _float_keys(cls, prefix=""):
    """Every float key of the config tree, found from the dataclasses (new keys included);
    optional blocks (``model.physical`` …) are left out, they need all their keys at once."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp, key = hints[f.name], prefix + f.name
        if dataclasses.is_dataclass(tp):
            yield from _float_keys(tp, key + ".")
        elif tp is float or (f.default is None and float in typing.get_args(tp)):
            yield key


NUMERIC_KEYS = [k for k in _float_keys(config.Config) if not k.startswith("model.")]
assert len(NUMERIC_KEYS) > 20


@pytest.mark.parametrize("key", NUMERIC_KEYS + ["model.eps", "model.base_mass"])
@pytest.mark.parametrize("value", [".inf", "-.inf", ".nan", "'inf'", "'nan'", "1e400", str(10**400)])
def test_non_finite_number_names_key(paper_config_path, key, value):
    with pytest.raises(ConfigError, match=rf"{key.replace('.', '[.]')}: must be a finite number"):
        config.load(paper_config_path, [f"{key}={value}"])


@pytest.mark.parametrize("override, message", [
    ("observer.noise_seed=-1", r"observer\.noise_seed: must be >= 0"),
    ("rig.cpu=-1", r"rig\.cpu: must be >= 0"),
    ("rig.cpu=5000", r"rig\.cpu: must be <= 1023"),
    ("rig.realtime_priority=0", r"rig\.realtime_priority: must be >= 1"),
    ("rig.realtime_priority=100", r"rig\.realtime_priority: must be <= 99"),
    (f"rig.sensor_timeout_cycles={2**70}", r"rig\.sensor_timeout_cycles: must fit in 64 bits"),
    ("initial.shape_amplitude=1.7e308", r"initial\.shape_amplitude: .* overflows"),
    ("time.duration=1e9", r"time\.duration: .* values per history"),
])
def test_out_of_range_integer_and_history(paper_config_path, override, message):
    with pytest.raises(ConfigError, match=message):
        config.load(paper_config_path, [override])


def test_grid_node_limit_is_named(paper_config_path):
    ok = config.load(paper_config_path, [f"grid.dx={1 / (config.MAX_NODES - 1)}", "time.dt=1e-4",
                                         "time.duration=0.01"])
    assert ok.nodes == config.MAX_NODES
    for dx in ("1e-4", "1e-5", "5e-324"):
        with pytest.raises(ConfigError, match=rf"grid\.dx: .*limit of {config.MAX_NODES} nodes"):
            config.load(paper_config_path, [f"grid.dx={dx}"])


def test_physical_block_that_overflows_eps(raw):
    raw["model"] = {"physical": {"length": 1e-200, "rho_A": 1.0, "kappa_G_A": 1e-200, "EI": 1e200,
                                 "base_mass": 1.0}}
    with pytest.raises(ConfigError, match=r"model\.(eps: must be a finite number|physical\.EI: gives)"):
        config.from_dict(raw)


BOMB = "[" + ", ".join(f"&x{i} [" + ", ".join([f"*x{i - 1}" if i else "lol"] * 9) + "]"
                       for i in range(9)) + "]"


def test_yaml_aliases_refused_in_set_and_file(paper_config_path, tmp_path):
    assert len(BOMB) < 600
    with pytest.raises(ConfigError, match=r"--set control\.c0:1:2: .*anchors and aliases") as info:
        config.load(paper_config_path, [f"control.c0={BOMB}"])
    assert len(str(info.value)) < 200
    path = tmp_path / "bomb.yaml"
    path.write_text(paper_config_path.read_text() + f"extra: {BOMB}\n")
    with pytest.raises(ConfigError, match=r"bomb\.yaml:\d+:\d+: not valid YAML: YAML anchors"):
        config.load(path)
    path.write_text("base: &b {eps: 1.0}\nmodel: *b\n")
    with pytest.raises(ConfigError, match="anchors and aliases"):
        config.load(path)


def test_long_values_are_cut_in_messages(paper_config_path):
    long = "x" * 100_000
    for override in (f"control.c0={long}", f"sim.scheme={long}", f"control.{long}=1", long):
        with pytest.raises(ConfigError) as info:
            config.load(paper_config_path, [override])
        assert len(str(info.value)) < 300


def test_yaml_error_is_one_line_with_position(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("model:\n  eps: 1.0\n  base_mass: [1, 2\n")
    with pytest.raises(ConfigError) as info:
        config.load(bad)
    assert "\n" not in str(info.value)
    assert str(info.value).startswith(f"{bad}:4:1: not valid YAML: ")


def test_binary_and_oversized_files(tmp_path):
    binary = tmp_path / "random.yaml"
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ConfigError, match=r"random\.yaml: not a text \(UTF-8\) config"):
        config.load(binary)
    nul = tmp_path / "nul.yaml"
    nul.write_bytes(b"model:\x00\x01\n")
    with pytest.raises(ConfigError, match=r"nul\.yaml: not valid YAML"):
        config.load(nul)
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * config.MAX_CONFIG_BYTES)
    with pytest.raises(ConfigError, match="larger than a config may be"):
        config.load(big)
    deep = tmp_path / "deep.yaml"
    deep.write_text("[" * 50_000)
    with pytest.raises(ConfigError, match="deep.yaml"):
        config.load(deep)


# ---------------------------------------------------------------- config.replaced

def test_replaced_overrides_dotted_keys(paper_config_path):
    cfg = config.load(paper_config_path)
    new = config.replaced(cfg, {"rig.rate_hz": 500.0, "time.dt": 0.005, "observer.noise.w0": 1e-3})
    assert (new.rig.rate_hz, new.time.dt, new.observer.noise.w0) == (500.0, 0.005, 1e-3)
    assert config.replaced(cfg, {}) == cfg
    assert cfg.rig.rate_hz == 1000.0  # the original is untouched


def test_replaced_validates_and_names_key(paper_config_path):
    cfg = config.load(paper_config_path)
    for overrides, key in [({"rig.rate_hz": -1.0}, "rig.rate_hz"), ({"rig.nope": 1}, "rig.nope"),
                           ({"control.c0": float("inf")}, "control.c0"),
                           ({"grid.dx.deeper": 1}, "grid.dx")]:
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            config.replaced(cfg, overrides)


def test_replaced_keeps_and_swaps_model_physical():
    bench = config.load(CONFIGS / "bench.yaml")
    assert bench.model.physical is not None
    assert config.replaced(bench, {"rig.rate_hz": 2000.0}).model == bench.model
    longer = config.replaced(bench, {"model.physical.length": 0.6})
    assert longer.model.eps == pytest.approx(bench.model.eps * (0.5 / 0.6) ** 2)
    plain = config.replaced(bench, {"model.eps": 0.3})  # ε given: the physical block goes
    assert (plain.model.physical, plain.model.eps, plain.model.base_mass) == (
        None, 0.3, bench.model.base_mass)
    dropped = config.replaced(bench, {"model.physical": None})
    assert (dropped.model.eps, dropped.model.base_mass) == (bench.model.eps, bench.model.base_mass)
    paper = config.load(CONFIGS / "paper.yaml")
    physical = config.replaced(paper, {"model.physical": dataclasses.asdict(bench.model.physical)})
    assert physical.model == bench.model


@pytest.mark.parametrize("name", config.embedded_names())
def test_to_tree_round_trips(name):
    cfg = config.load(f"embedded:{name}")
    assert config.from_dict(config.to_tree(cfg)) == cfg


def test_physical_block_with_unusable_scale(raw):
    raw["model"] = {"physical": {"length": 1e-160, "rho_A": 1.0, "kappa_G_A": 1.0, "EI": 1e-320,
                                 "base_mass": 1.0}}
    with pytest.raises(ConfigError, match=r"^model\.(eps|physical)"):
        config.from_dict(raw)


@pytest.mark.parametrize("item", [".=1", "a..b=1", "=1", "control.=1"])
def test_set_needs_a_dotted_key(paper_config_path, item):
    with pytest.raises(ConfigError, match="expected key.path=value"):
        config.load(paper_config_path, [item])


def test_rig_config_at_a_high_rate_names_the_rate(paper_config_path):
    from beamrig.rig.loop_config import rig_config

    fine = config.load(paper_config_path, ["grid.dx=0.00078125", "time.dt=0.0001",
                                           "time.duration=1"])
    with pytest.raises(ConfigError, match=r"^rig\.rate_hz: 100000 Hz .*values per history"):
        rig_config(fine, 100_000.0)


def test_a_duplicate_yaml_key_is_an_error_naming_both_lines(tmp_path):
    """YAML's default keeps the last of two equal keys, silently (issue 28, item 7)."""
    from beamrig import config
    from beamrig.errors import ConfigError

    path = tmp_path / "dup.yaml"
    text = (CONFIGS / "paper.yaml").read_text() + "\ntime:\n  duration: 1.0\n"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"duplicate key 'time' \(first at line \d+\)"):
        config.load(path)
