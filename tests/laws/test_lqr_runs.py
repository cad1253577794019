"""``control.law: lqr`` in every command: simulate, modes, tune, demo (control + plant), exact
replay (max |ΔU| = 0) and what-if replays that switch the law; logs say which law ran."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading

import numpy as np
import pytest

from beamrig import config
from beamrig.cli.main import main
from beamrig.log.reader import read_log
from beamrig.protocol.bus import open_bus
from beamrig.replay import replay
from beamrig.rig.controller import ControllerNode, open_controller_log
from beamrig.rig.loop_config import rig_config
from beamrig.rig.plant_node import PlantNode

from ..conftest import CONFIGS

RATE_HZ = 200
#: a strip with 0.5 % modal damping: the undamped element model lets the modes above K grow
#: under the LQG loop (spillover; refused, tests/laws/test_loop.py)
STRIP = ["control.law=lqr", "plant.damping.modal_ratio=0.005"]
#: the paper beam on the backstepping observer (energy scheme: the plant has damping)
PAPER = ["control.law=lqr", "control.lqr.modes=2", "plant.damping.modal_ratio=0.005",
         "sim.scheme=energy"]


def _live_run(path, name: str, sets: list[str]) -> dict:
    """Plant (thread, lockstep) and controller (this thread) on a virtual bus, logged."""
    cfg = config.load(CONFIGS / f"{name}.yaml", [f"rig.rate_hz={RATE_HZ}", "rig.collect_window=0.9",
                                                 "rig.lockstep=true", *sets])
    bus = f"virtual:lqr-{os.getpid()}-{path.stem}"
    with open_controller_log(path, rig_config(cfg, RATE_HZ), bus) as log, \
            open_bus(bus) as plant_bus, open_bus(bus) as control_bus:
        plant = PlantNode(cfg, plant_bus, mode="lockstep")
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        node = ControllerNode(cfg, control_bus, rate_hz=RATE_HZ, duration_s=1.5, log=log)
        try:
            summary = node.run().to_json()
        finally:
            plant.stop()
            thread.join(5.0)
    return summary


@pytest.fixture(scope="module", params=[("aluminium-strip", STRIP), ("paper-observer", PAPER)],
                ids=["modal", "backstepping"])
def lqr_log(request, tmp_path_factory):
    name, sets = request.param
    path = tmp_path_factory.mktemp("lqr") / f"{name}.mcap"
    summary = _live_run(path, name, sets)
    return summary, path


def test_the_live_loop_runs_lqr_and_replays_it_exactly(lqr_log):
    summary, path = lqr_log
    assert summary["law"] == "lqr" and summary["fault"] is None
    contents = read_log(path)
    assert contents.config["control"]["law"] == "lqr" and contents.metadata["beamrig"]["law"] == "lqr"
    steps = contents.steps.data
    assert np.count_nonzero(steps["phase"] == 1) > 0.2 * RATE_HZ  # the law ran
    assert np.abs(steps["u_n"]).max() > 0.0
    exact = replay(contents)
    assert exact.max_abs_command_diff == 0.0
    np.testing.assert_array_equal(exact.replayed.u_n, steps["u_n"])
    assert not exact.what_if and exact.consistent, [m.message for m in exact.mismatches]


def test_what_if_switches_the_law_both_ways(lqr_log):
    _, path = lqr_log
    contents = read_log(path)
    to_passivity = replay(contents, sets=["control.law=passivity"])
    assert to_passivity.what_if and to_passivity.changed["control.law"] == ("lqr", "passivity")
    assert to_passivity.max_abs_command_diff > 0.0
    # and back: the what-if config with the law switched again is the logged run
    back = replay(contents, sets=["control.law=lqr"])
    assert back.max_abs_command_diff == 0.0


def test_simulate_with_lqr_names_the_law_and_settles(capsys):
    assert main(["simulate", str(CONFIGS / "aluminium-strip.yaml"), "--json",
                 *(a for s in STRIP for a in ("--set", s))]) in (0, 1)
    out = json.loads(capsys.readouterr().out)
    assert out["law"] == "lqr" and out["lqr_modes"] == 4 and out["observer_kind"] == "modal"
    assert out["settling_time_s"] is not None and out["result"] == "ok"


def test_simulate_refuses_an_lqg_loop_unstable_on_the_undamped_model(capsys):
    assert main(["simulate", str(CONFIGS / "paper.yaml"), "--set", "control.law=lqr"]) == 2
    err = capsys.readouterr().err
    assert "control.lqr" in err and "closed-loop eigenvalue" in err


@pytest.mark.long  # LQG closed-loop modes on the grid for both laws: ≈ 8 s here
def test_modes_lists_the_lqg_loop_and_both_laws_margins(capsys):
    args = ["modes", str(CONFIGS / "aluminium-strip.yaml"), "--json",
            *(a for s in STRIP for a in ("--set", s))]
    assert main(args) == 0
    lqr = json.loads(capsys.readouterr().out)
    assert main(args + ["--set", "control.law=passivity"]) == 0
    passivity = json.loads(capsys.readouterr().out)
    assert lqr["law"] == "lqr" and passivity["law"] == "passivity"
    for out in (lqr, passivity):
        m = out["margins"]
        assert m["loop_stable"] and m["gain_margin"] > 1.0 and m["delay_margin_s"] > 0.0
    # the LQR buys its speed with delay margin (docs/lqr.md)
    assert lqr["margins"]["delay_margin_s"] < passivity["margins"]["delay_margin_s"]


@pytest.mark.slow
def test_tune_lqr_finds_faster_weights_within_the_force_limit(capsys):
    args = ["tune", str(CONFIGS / "aluminium-strip.yaml"), "--law", "lqr", "--json",
            "--set", "grid.dx=0.05", *(a for s in STRIP for a in ("--set", s))]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["law"] == "lqr" and out["r"] > 0 and out["q_base"] > 0
    assert out["max_abs_force_N"] <= out["force_limit_N"] * (1 + 1e-9)
    assert out["slowest_decay_rate_per_s"] >= out["slowest_decay_rate_per_s_before"]
    assert out["margins"]["gain_margin"] > 1.0


@pytest.mark.slow
def test_demo_runs_the_lqr_law(tmp_path):
    log = tmp_path / "demo.mcap"
    proc = subprocess.run([sys.executable, "-m", "beamrig", "demo", "--config",
                           str(CONFIGS / "aluminium-strip.yaml"), "--log", str(log), "--json",
                           "--duration", "1", "--rate", str(RATE_HZ), "--in-process",
                           "--set", "rig.max_missed_fraction=0.5",
                           *(a for s in STRIP for a in ("--set", s))],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["fault"] is None and summary["law"] == "lqr"
    assert read_log(log).config["control"]["law"] == "lqr"
