"""Replay of a real live run: exact with the logged config, open-loop what-if otherwise.

The live run is the controller against the simulated plant (lockstep) on a virtual
bus, logged by the real writer process, once per module.
"""

from __future__ import annotations

import dataclasses
import json
import os
import threading

import numpy as np
import pytest
import yaml
from mcap.writer import Writer

from beamrig import config
from beamrig.cli.main import main
from beamrig.errors import ConfigError, LogFormatError
from beamrig.log.metadata import flatten
from beamrig.log.reader import Series, read_log
from beamrig.replay import FIXED_KEYS, config_tree, loop_rate, replay, what_if_config
from beamrig.log.writer import LogWriter
from beamrig.protocol.bus import open_bus
from beamrig.rig.controller import ControllerNode, open_controller_log
from beamrig.rig.loop_config import rig_config
from beamrig.rig.plant_node import PlantNode
from tests.conftest import CONFIGS

RATE_HZ = 200
SUMMARY_KEYS = {"file", "clean", "stopped_because", "steps", "missing_cycles", "rate_hz",
                "rate_source", "what_if", "open_loop", "changed", "max_abs_command_diff",
                "settling_time_s", "logged_settling_time_s", "replay_speed_x", "replay_s",
                "read_s", "logged", "replayed"}
RUN_KEYS = {"max_abs_u_n", "rms_u_n", "settling_time_s", "final_v_hat"}
TIMING_KEYS = ("replay_speed_x", "replay_s", "read_s")


def _user_config():
    return config.load(CONFIGS / "paper-observer.yaml",
                       [f"rig.rate_hz={RATE_HZ}", "rig.collect_window=0.9"])


def _live_run(path, *, stop_after_s: float | None = None) -> dict:
    """Plant (thread) and controller (this thread) on a fresh virtual bus, logged to ``path``."""
    cfg = _user_config()
    bus = f"virtual:replay-{os.getpid()}-{path.stem}"
    with open_controller_log(path, rig_config(cfg, RATE_HZ), bus) as log, \
            open_bus(bus) as plant_bus, open_bus(bus) as control_bus:
        plant = PlantNode(cfg, plant_bus, mode="lockstep")
        plant_thread = threading.Thread(target=plant.run, daemon=True)
        plant_thread.start()
        node = ControllerNode(cfg, control_bus, rate_hz=RATE_HZ, duration_s=1.5, log=log)
        if stop_after_s is not None:
            threading.Timer(stop_after_s, node.stop).start()
        try:
            summary = node.run().to_json()
        finally:
            plant.stop()
            plant_thread.join(5.0)
    summary["events"] = [e.name for e in node.events]
    return summary


@pytest.fixture(scope="module")
def live_log(tmp_path_factory):
    """A 1.5 s run.  On a busy machine the drive may fault on a starved loop; such a
    run must replay exactly too (the fault cycle's command is zero, phase stopping)."""
    path = tmp_path_factory.mktemp("replay") / "run.mcap"
    _live_run(path)
    return path


@pytest.fixture(scope="module")
def contents(live_log):
    return read_log(live_log)


@pytest.fixture(scope="module")
def exact(contents):
    return replay(contents)


def test_exact_replay_reproduces_every_command(contents, exact):
    steps = contents.steps.data
    assert exact.steps == len(steps)
    assert np.count_nonzero(steps["phase"] == 1) > 0.2 * RATE_HZ  # the law ran
    assert exact.max_abs_command_diff == 0.0
    np.testing.assert_array_equal(exact.replayed.u_n, steps["u_n"])
    # the loop refreshes V̂ every few cycles, replay every cycle: each logged value is
    # a replayed one (or the 0 before the first refresh)
    assert np.all(np.isin(steps["v_hat"], np.append(exact.replayed.v_hat, 0.0)))
    assert exact.replayed.v_hat[-1] > 0
    np.testing.assert_array_equal(exact.replayed.w_hat_1, steps["w_hat_1"])
    np.testing.assert_array_equal(exact.replayed.w_hat_norm, exact.logged.w_hat_norm)
    assert np.abs(steps["u_n"]).max() > 0.01  # the law did act
    assert (exact.rate_hz, exact.rate_source, exact.what_if) == (RATE_HZ, "config", False)
    assert exact.missing_cycles == 0 and exact.clean
    # the copies of the config agree, and so do U, ŵ(1), V̂ and ‖ŵ‖
    assert exact.consistent, [m.message for m in exact.mismatches]


def test_replay_is_deterministic(live_log, exact):
    again = replay(live_log)
    for name in ("u_n", "v_hat", "w_hat_1", "w_hat_norm"):
        np.testing.assert_array_equal(getattr(again.replayed, name), getattr(exact.replayed, name))
    first, second = exact.summary(), again.summary()
    for key in (*TIMING_KEYS, "file"):
        first.pop(key), second.pop(key)
    assert first == second


def test_what_if_gain_changes_commands_not_the_estimate(contents, exact):
    what_if = replay(contents, sets=["control.c1=3.0"])
    assert what_if.what_if and what_if.changed == {"control.c1": (1.75, 3.0)}
    assert what_if.max_abs_command_diff > 1e-3
    summary = what_if.summary()
    assert summary["open_loop"] is True
    assert summary["logged"] == exact.summary()["logged"]  # the logged side is the log
    assert summary["replayed"]["max_abs_u_n"] != summary["logged"]["max_abs_u_n"]
    # open loop: the observer sees the logged measurements, whatever the gains
    np.testing.assert_array_equal(what_if.replayed.v_hat, exact.replayed.v_hat)
    active = contents.steps.data["phase"] == 1
    np.testing.assert_array_equal(what_if.replayed.u_n[~active], 0.0)


def test_what_if_observer_settings_from_an_override_file(contents, exact, tmp_path):
    override = tmp_path / "observer.yaml"
    override.write_text(yaml.safe_dump({"observer": {"variant": "paper", "c0_tilde": 1.5}}))
    what_if = replay(contents, override=override)
    assert set(what_if.changed) == {"observer.variant", "observer.c0_tilde"}
    assert not np.array_equal(what_if.replayed.v_hat, exact.replayed.v_hat)
    # ŵ(1) ≡ W whatever the observer: the base estimate is the encoder
    np.testing.assert_array_equal(what_if.replayed.w_hat_1, exact.replayed.w_hat_1)


def test_grid_change_is_allowed(contents):
    coarse = replay(contents, sets=["grid.dx=0.05"])
    assert coarse.changed["grid.dx"] == (0.025, 0.05) and coarse.config.nodes == 21
    assert coarse.steps == len(contents.steps)


@pytest.mark.parametrize("override", ["rig.rate_hz=500", "time.dt=0.001", "rig.collect_window=0.5",
                                      "sim.scheme=energy"])
def test_keys_a_replay_cannot_change_are_refused_by_name(contents, override):
    key = override.partition("=")[0]
    assert key in FIXED_KEYS
    with pytest.raises(ConfigError, match=f"^{key}: cannot change in a replay"):
        replay(contents, sets=[override])


def test_plant_section_is_refused_by_name(contents):
    """The simulated plant's non-idealities never reach the replayed computation."""
    with pytest.raises(ConfigError, match=r"^plant\.[a-z_.]+: cannot change in a replay .*"
                                          "only the simulated plant uses it"):
        replay(contents, sets=["plant.sensor.delay_s=0.001"])


def test_unchanged_fixed_keys_are_accepted(contents):
    assert not replay(contents, sets=[f"rig.rate_hz={RATE_HZ}"]).what_if


def test_rate_recovered_from_the_steps_when_the_config_is_the_users(contents):
    """A log holding the config before ``rig_config`` (another ``--rate``) still replays exactly."""
    user = config.load(CONFIGS / "paper-observer.yaml", ["rig.collect_window=0.9"])  # 1 kHz
    tree = user.to_dict()
    result = replay(dataclasses.replace(  # all three copies of the config, as such a log has them
        contents, config=tree, attachments={"config.json": json.dumps(tree).encode()},
        metadata={**contents.metadata, "config": flatten(tree)}))
    assert (result.rate_hz, result.rate_source) == (RATE_HZ, "steps")
    assert result.max_abs_command_diff == 0.0 and result.consistent


def test_loop_rate_from_the_step_spacing():
    cfg = _user_config()
    assert loop_rate(cfg, np.arange(10) * 0.005) == (RATE_HZ, "config")
    assert loop_rate(cfg, np.arange(10) * 0.002) == (500.0, "steps")
    assert loop_rate(cfg, np.arange(10) * 3_333_333e-9) == (300.0, "steps")
    rate, source = loop_rate(cfg, np.arange(10) * 7e-9)
    assert source == "steps" and rate == pytest.approx(1e9 / 7)
    with pytest.raises(LogFormatError):
        loop_rate(cfg, np.zeros(5))


def test_truncated_log_replays_its_complete_steps(live_log, exact, tmp_path):
    cut = tmp_path / "cut.mcap"
    data = live_log.read_bytes()
    cut.write_bytes(data[:int(0.6 * len(data))])
    truncated = replay(cut)
    assert not truncated.clean and truncated.stopped_because
    assert 0 < truncated.steps < exact.steps
    assert truncated.steps == len(read_log(cut).steps)
    assert truncated.max_abs_command_diff == 0.0
    np.testing.assert_array_equal(truncated.replayed.u_n, exact.replayed.u_n[:truncated.steps])


def test_physical_config_round_trips_and_switches_to_eps():
    tree = config.read_raw(CONFIGS / "paper.yaml")
    tree["model"] = {"physical": {"length": 0.5, "rho_A": 2.0, "kappa_G_A": 4e5, "EI": 1e5,
                                  "base_mass": 1.0}}
    cfg = config.from_dict(tree)
    assert config.from_dict(config_tree(cfg.to_dict())) == cfg
    changed_cfg, changed = what_if_config(cfg, sets=["model.eps=0.5", "model.base_mass=0.1"])
    assert changed_cfg.model.physical is None and changed_cfg.model.eps == 0.5
    assert changed["model.eps"] == (cfg.model.eps, 0.5)


# ----------------------------------------------------------------- bad input

def _foreign_mcap(path):
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="someone-else 1.0")
        writer.finish()


@pytest.fixture(scope="module")
def bad_files(live_log, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bad")
    data = live_log.read_bytes()
    files = {
        "empty": b"",
        "random": np.random.default_rng(1).integers(0, 256, 4096, dtype=np.uint8).tobytes(),
        "png": b"\x89PNG\r\n\x1a\n" + bytes(64),
        "garbled_header": data[:8] + bytes(range(256)) * 4 + data[8 + 1024:],
        "head_only": data[:200],
    }
    paths = {}
    for name, content in files.items():
        paths[name] = tmp / f"{name}.mcap"
        paths[name].write_bytes(content)
    paths["foreign"] = tmp / "foreign.mcap"
    _foreign_mcap(paths["foreign"])
    paths["no_steps"] = tmp / "no_steps.mcap"
    with LogWriter(paths["no_steps"], _user_config()):
        pass  # an empty run: head, config and close record only
    return paths


@pytest.mark.parametrize("name", ["empty", "random", "png", "garbled_header", "head_only",
                                  "foreign", "no_steps"])
def test_bad_files_give_one_clear_error(bad_files, name, capsys):
    with pytest.raises(LogFormatError, match=str(bad_files[name])):
        replay(bad_files[name])
    assert main(["replay", str(bad_files[name])]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("error: ") and err.count("\n") == 1
    assert "Traceback" not in err


def test_empty_run_names_the_missing_steps(bad_files):
    with pytest.raises(LogFormatError, match="no /step records"):
        replay(bad_files["no_steps"])


def test_log_without_config_is_refused(contents):
    with pytest.raises(LogFormatError, match="no /config"):
        replay(dataclasses.replace(contents, config=None))


def test_steps_that_do_not_advance_are_refused(contents):
    frozen = contents.steps.data.copy()
    frozen["t"] = 0.0
    with pytest.raises(LogFormatError, match=f"^{contents.path}: the /step times do not increase"):
        replay(dataclasses.replace(contents, steps=Series(contents.steps.log_time_ns, frozen)))


def test_log_lacking_replay_fields_is_refused(contents):
    data = contents.steps.data
    names = [n for n in data.dtype.names if n != "phase"]
    old = Series(contents.steps.log_time_ns, data[names])
    with pytest.raises(LogFormatError, match="lacks phase"):
        replay(dataclasses.replace(contents, steps=old))


# ----------------------------------------------------------------- CLI

def test_cli_json_keys(live_log, capsys):
    assert main(["replay", str(live_log), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert SUMMARY_KEYS | {"consistent", "mismatches"} <= set(summary)
    assert summary["consistent"] is True and summary["mismatches"] == []
    assert RUN_KEYS <= set(summary["logged"]) and RUN_KEYS <= set(summary["replayed"])
    assert summary["max_abs_command_diff"] == 0.0 and summary["open_loop"] is False
    assert summary["replay_speed_x"] > 0


def test_cli_what_if_plot_and_table(live_log, tmp_path, capsys):
    assert main(["replay", str(live_log), "--set", "control.c1=3.0", "--json",
                 "--plot", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["open_loop"] is True
    assert summary["changed"] == {"control.c1": {"logged": 1.75, "replayed": 3.0}}
    figure = tmp_path / "replay_compare.png"
    assert summary["figures"] == [str(figure)] and figure.stat().st_size > 10_000
    assert main(["replay", str(live_log), "--set", "control.c1=3.0"]) == 0
    table = capsys.readouterr().out
    assert "open loop" in table and "control.c1: 1.75 -> 3.0" in table


def test_cli_refuses_the_rate_by_name(live_log, capsys):
    assert main(["replay", str(live_log), "--set", "rig.rate_hz=1000"]) == 2
    assert capsys.readouterr().err.startswith("error: rig.rate_hz: cannot change in a replay")


# ----------------------------------------------------------------- a stop mid-way

def test_run_stopped_mid_way_replays_exactly(tmp_path):
    """The stop is seen in a running cycle: logged as stopping, with a zero command."""
    path = tmp_path / "stopped.mcap"
    summary = _live_run(path, stop_after_s=0.8)
    contents = read_log(path)
    phases = contents.steps.data["phase"]
    assert "STOP" in summary["events"] or summary["fault"] is not None
    stop = np.flatnonzero((phases[:-1] == 1) & (phases[1:] == 2))[0] + 1
    assert contents.steps.data["u_n"][stop] == 0.0  # zeroed in the cycle the stop was seen
    assert replay(contents).max_abs_command_diff == 0.0
