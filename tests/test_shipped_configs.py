"""Every shipped config (configs/*.yaml and the embedded copies) runs through the live
commands: ``plant --rate`` (the model.physical bug of issue 10 item 7), ``control``
against a plant, and ``demo --in-process`` (files only: the embedded copies are
checked equal to them).  Short lockstep runs on virtual buses;
what is checked is the path (the config is accepted, the run ends without a fault),
not timing."""

from __future__ import annotations

import json
import threading

import pytest

from beamrig import config
from beamrig.cli.main import main
from beamrig.protocol.bus import open_bus
from beamrig.rig.plant_node import PlantNode
from tests.conftest import CONFIGS
from tests.rig.live import unique_bus

SHIPPED = [str(p) for p in sorted(CONFIGS.glob("*.yaml"))] + [
    f"embedded:{name}" for name in config.embedded_names()]
RATE = "50"  # slow enough for a loaded 2-core machine; the rate itself is not under test
# Timeouts of 10 cycles (200 ms) ride through scheduling stalls.
# bench.yaml requires its real-time settings; granted or not is tests/rig/test_realtime_scope.py's
# subject, so the configs also run where SCHED_FIFO or the PM QoS device is not permitted …
#: … nor its timing: a loaded host's few overruns of a 0.4 s run would make the verdict degraded;
#: … nor the start window: at 50 Hz the arming takes 0.24 s, in which the simulated beam, released
#: from its initial shape, swings bench.yaml's base 5.6 mm (at its own 1 kHz: 0.1 mm)
SETS = ["--set", "rig.collect_window=0.9", "--set", "rig.sensor_timeout_cycles=10",
        "--set", "rig.require_realtime=false", "--set", "rig.max_missed_fraction=0.5",
        "--set", "rig.start_window_m=0.05"]


def test_every_config_is_shipped_embedded_too():
    assert sorted(p.split("/")[-1][:-5] for p in SHIPPED if not p.startswith("embedded:")) \
        == config.embedded_names()
    for name in config.embedded_names():
        assert config.load(f"embedded:{name}") == config.load(CONFIGS / f"{name}.yaml")


@pytest.mark.parametrize("spec", SHIPPED)
def test_plant_with_rate(capsys, spec):
    code = main(["plant", "--bus", unique_bus(), "--config", spec, "--rate", RATE,
                 "--duration", "0.1", "--json", *SETS])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert json.loads(out)["rate_hz"] == float(RATE)


@pytest.mark.parametrize("spec", SHIPPED)
def test_control_against_plant(capsys, spec):
    bus = unique_bus()
    cfg = config.load(spec, [s for s in SETS if s != "--set"])
    with open_bus(bus) as plant_bus:
        plant = PlantNode(cfg, plant_bus, rate_hz=float(RATE))
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        try:
            code = main(["control", "--bus", bus, "--config", spec, "--rate", RATE,
                         "--duration", "0.4", "--json", *SETS])
        finally:
            plant.stop()
            thread.join(5.0)
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert code == 0 and summary["fault"] is None, err
    assert summary["rate_hz"] == float(RATE) and summary["cycles"] > 0
    assert plant.summary()["cycles"] > 0


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
@pytest.mark.parametrize("spec", [s for s in SHIPPED if not s.startswith("embedded:")])
def test_demo_in_process(capsys, tmp_path, spec):
    log = tmp_path / "demo.mcap"
    code = main(["demo", "--in-process", "--config", spec, "--rate", RATE, "--duration", "0.4",
                 "--log", str(log), "--json", *SETS])
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert summary["fault"] is None, err
    # 50 Hz is not every config's rate: a beam whose modes it does not resolve may gain
    # energy in 0.4 s, and the verdict (rig/verdict.py) rightly says so, exit 1
    assert all("energy grew" in reason for reason in summary["degraded_reasons"]), err
    assert code == (0 if summary["result"] == "ok" else 1)
    assert log.stat().st_size > 0
