"""Issue 22 item 3: on a bus that may move a real stage, no paper defaults and a log by default."""

from __future__ import annotations

import argparse

import pytest

from beamrig.cli import live
from beamrig.cli.main import main
from beamrig.errors import BeamrigError
from beamrig.protocol import bus as B


@pytest.mark.parametrize("spec, simulated", [
    ("virtual", True), ("virtual:rig", True), ("udp_multicast", True), ("udp_multicast:40000", True),
    ("vcan0", True), ("socketcan:vcan3", True),
    ("can0", False), ("socketcan:can1", False), ("pcan:PCAN_USBBUS1", False), ("slcan:/dev/ttyACM0", False)])
def test_which_buses_are_simulated(spec, simulated):
    assert B.is_simulated(spec) is simulated


@pytest.fixture
def no_bus(monkeypatch):
    """Opening any bus fails the test: the refusal must come before it."""
    def refuse(*args, **kwargs):
        raise AssertionError("the bus was opened")
    monkeypatch.setattr(B, "open_bus", refuse)


@pytest.mark.parametrize("command", ["control", "plant"])
@pytest.mark.parametrize("spec", ["can0", "pcan:PCAN_USBBUS1"])
def test_a_hardware_bus_without_config_is_refused_before_the_bus_opens(capsys, no_bus, command, spec):
    code = main([command, "--bus", spec, "--duration", "0.1"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: --config is required on bus " + spec), err


def test_a_simulated_bus_keeps_the_default_config():
    args = argparse.Namespace(config=None, bus="virtual:x")
    assert live.rig_config_path(args) == live.DEFAULT_RIG_CONFIG
    with pytest.raises(BeamrigError, match="--config is required on bus can0"):
        live.rig_config_path(argparse.Namespace(config=None, bus="can0"))
    assert live.rig_config_path(argparse.Namespace(config="configs/bench.yaml", bus="can0")) == "configs/bench.yaml"


@pytest.mark.parametrize("spec, log, no_log, expected", [
    ("can0", None, False, "runs/"), ("can0", "x.mcap", False, "x.mcap"), ("can0", None, True, None),
    ("virtual:x", None, False, None), ("vcan0", "d/", False, "d/")])
def test_a_hardware_run_is_logged_by_default(spec, log, no_log, expected):
    assert live.default_log(argparse.Namespace(bus=spec, log=log, no_log=no_log)) == expected


def test_control_on_a_hardware_bus_logs_to_runs(monkeypatch, tmp_path, capsys):
    """The CLI hands the session a fresh file under runs/ (the bus itself is not opened here)."""
    from beamrig.rig import session

    seen = {}

    def fake(cfg, bus_spec, **kwargs):
        seen.update(kwargs, bus=bus_spec)
        raise BeamrigError("stopped before the bus")

    monkeypatch.setattr(session, "run_controller", fake)
    monkeypatch.chdir(tmp_path)
    config = str(live.Path(__file__).parent.parent / "configs" / "bench.yaml")
    assert main(["control", "--bus", "can0", "--config", config]) == 2
    assert seen["bus"] == "can0" and seen["log_file"].parent.resolve() == tmp_path / "runs"
    assert seen["log_file"].name.startswith("beamrig-") and seen["log_file"].suffix == ".mcap"
    assert main(["control", "--bus", "can0", "--config", config, "--no-log"]) == 2
    assert seen["log_file"] is None
    assert main(["control", "--bus", "can0", "--config", config, "--no-log", "--log", "a.mcap"]) == 2
    assert "--log and --no-log" in capsys.readouterr().err
