"""Edited logs never replay as exact (issue 10 item 9): the copies of the config are
cross-checked, and the logged U, ŵ(1), V̂, ŵ against the replay."""

from __future__ import annotations

import json

import pytest

from beamrig import config
from beamrig.cli.main import main
from beamrig.offline import simulate_configured
from beamrig.offline.log import write_simulation_log
from beamrig.replay import replay
from tests.conftest import CONFIGS
from tests.log.tamper import tampered


@pytest.fixture(scope="module")
def observed_log(tmp_path_factory):
    """The paper's observer-based run, 1 s, as a log (one /step per step, shapes too)."""
    cfg = config.load(CONFIGS / "paper-observer.yaml", ["time.duration=1.0"])
    path = tmp_path_factory.mktemp("tamper") / "observed.mcap"
    write_simulation_log(simulate_configured(cfg), path)
    return path


def _set(section: str, key: str, value):
    def edit(tree: dict) -> None:
        tree[section][key] = value
    return edit


def test_untouched_log_replays_exactly_and_consistently(observed_log):
    result = replay(observed_log)
    assert result.consistent and result.max_abs_command_diff == 0.0


@pytest.mark.parametrize("copy", ["message", "attachment", "metadata"])
def test_one_edited_copy_of_the_config_is_named(observed_log, tmp_path, copy):
    bad = tampered(observed_log, tmp_path / "t.mcap", _set("model", "eps", 0.5), copies=(copy,))
    result = replay(bad)
    assert not result.consistent
    assert [m.quantity for m in result.mismatches][0] == "config"
    assert "model.eps" in result.mismatches[0].message


@pytest.mark.parametrize("section, key, value, quantity", [
    ("model", "eps", 0.5, "V̂"),  # the estimate changes, and with it V̂
    ("control", "c1", 2.0, "U"),  # only the law changes
])
def test_consistently_edited_parameters_show_in_the_recomputation(
        observed_log, tmp_path, section, key, value, quantity):
    bad = tampered(observed_log, tmp_path / "t.mcap", _set(section, key, value))
    result = replay(bad)
    found = {m.quantity: m for m in result.mismatches}
    assert quantity in found and "config" not in found
    assert found[quantity].step is not None and found[quantity].cycle is not None


def test_edited_grid_is_noticed_by_the_shape_node_count(observed_log, tmp_path):
    bad = tampered(observed_log, tmp_path / "t.mcap", _set("grid", "dx", 0.05))
    result = replay(bad)
    nodes = next(m for m in result.mismatches if m.quantity == "shape nodes")
    assert "41 nodes" in nodes.message and "grid 21" in nodes.message


def test_cli_exact_replay_of_an_edited_log_exits_1_naming_the_step(observed_log, tmp_path, capsys):
    bad = tampered(observed_log, tmp_path / "t.mcap", _set("control", "c1", 2.0))
    assert main(["replay", str(bad), "--json"]) == 1
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert summary["consistent"] is False and summary["max_abs_command_diff"] > 0
    first = summary["mismatches"][0]
    assert first["quantity"] == "U" and isinstance(first["step"], int)
    assert err.startswith(f"error: {bad}: the exact replay differs from the log: U differs at step ")
    assert err.count("\n") == 1


def test_what_if_on_an_inconsistent_log_fails_too(observed_log, tmp_path, capsys):
    bad = tampered(observed_log, tmp_path / "t.mcap", _set("model", "eps", 0.5),
                   copies=("message",))
    assert main(["replay", str(bad), "--set", "control.c1=3.0"]) == 1
    assert "the log is inconsistent: config differs" in capsys.readouterr().err


def test_what_if_on_a_consistent_log_compares_nothing_with_the_log(observed_log):
    assert replay(observed_log, sets=["control.c1=3.0"]).consistent
