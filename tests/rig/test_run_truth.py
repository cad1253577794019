"""A run's record and its plant's summary tell the truth (issue 28, items 4, 5, 7)."""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from beamrig.protocol import frames as F
from beamrig.protocol.bus import open_bus
from beamrig.rig.controller import open_controller_log
from beamrig.rig.faults import FaultPlan
from beamrig.rig.plant_node import PlantNode
from tests.conftest import CONFIGS
from tests.rig.live import realtime_cfg, rig_cfg, run_pair, unique_bus


@pytest.mark.quiet  # wall-clock timing: runs alone under -n 2 (tests/conftest.py)
def test_a_killed_log_writer_is_a_log_failed_event_and_the_run_goes_on(tmp_path):
    cfg = rig_cfg()
    log = open_controller_log(tmp_path / "run.mcap", cfg, "virtual")
    killed = {}

    def kill_writer(node, plant):
        while node.status.phase.name != "RUNNING":
            time.sleep(0.01)
        time.sleep(0.5)
        killed["t"] = (time.monotonic_ns() - node._t0_ns) / 1e9  # the events' clock
        os.kill(log.writer_pid, signal.SIGKILL)

    try:
        summary, node, _ = run_pair(cfg, duration_s=2.0, log=log, during=kill_writer)
    finally:
        log.close()
    assert summary["fault"] is None  # the drive was as safe as before: the run went on
    assert summary["running_cycles"] >= 2.0 * 50
    assert "killed by SIGKILL" in summary["log_failure"]
    failed = [e for e in node.events if e.name == "LOG_FAILED"]
    assert len(failed) == 1 and "killed by SIGKILL" in failed[0].message
    assert 0.0 <= failed[0].t - killed["t"] < 1.0  # noticed within a second


@pytest.mark.quiet  # wall-clock timing: runs alone under -n 2 (tests/conftest.py)
def test_the_plant_counts_the_steps_a_stall_made_it_skip():
    cfg = realtime_cfg()
    with open_bus(unique_bus()) as bus:
        plant = PlantNode(cfg, bus, mode="realtime")
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        time.sleep(0.3)
        with plant._lock:  # the model thread cannot step: a 0.5 s stall of the plant
            time.sleep(0.5)
        time.sleep(0.3)
        plant.stop()
        thread.join(5)
    summary = plant.summary()
    assert summary["steps_skipped"] >= 0.4 * 50 - 2  # it used to say nothing about them
    assert 0.4 <= summary["longest_stall_s"] <= 0.7


def test_a_plant_that_stops_with_its_drive_enabled_disables_it_and_says_so():
    with open_bus(unique_bus()) as bus:
        plant = PlantNode(rig_cfg(), bus)
        plant.drive.machine.state = F.DriveState.ENABLED  # a master that never sent DISABLE
        plant.drive.machine.force_n = 1.0
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        time.sleep(0.2)
        plant.stop()
        thread.join(5)
    summary = plant.summary()
    assert summary["drive_state"] == "DISABLED" and plant.drive.force_n == 0.0
    assert summary["drive_state_at_stop"] == "ENABLED"
    assert any("DISABLED_AT_STOP" in line for line in summary["events"])


def test_the_demo_checks_its_output_directories_before_the_plant_starts(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    t0 = time.monotonic()
    run = subprocess.run([sys.executable, "-m", "beamrig", "demo", "--duration", "1",
                          "--log", str(tmp_path / "demo.mcap"), "--figures", str(blocker / "figs")],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    assert "figures directory" in run.stderr and "not writable" in run.stderr
    assert "simulated plant running" not in run.stdout  # refused before, not after the run
    assert time.monotonic() - t0 < 60


@pytest.mark.parametrize("cli_rate, config, expected", [
    (None, "embedded:aluminium-strip", 1000.0),  # it ran at the demo's 100 Hz
    (None, "embedded:paper-observer", 100.0),  # no rig.rate_hz: the paper's step in real time
    (250.0, "embedded:aluminium-strip", 250.0),
])
def test_the_demo_runs_at_the_configs_rate_unless_told(cli_rate, config, expected):
    from beamrig.cli.demo import demo_rate

    rate, why = demo_rate(argparse.Namespace(rate=cli_rate), config, [])
    assert rate == expected and why


def test_the_demo_rate_follows_a_set_rate():
    from beamrig.cli.demo import demo_rate

    rate, why = demo_rate(argparse.Namespace(rate=None), str(CONFIGS / "paper-observer.yaml"),
                          ["rig.rate_hz=200"])
    assert rate == 200.0 and "rig.rate_hz" in why


@pytest.mark.slow
def test_ctrl_c_during_the_demos_start_up_interrupts_it_at_once(tmp_path):
    """It waited for the JIT (15 s), then ran 3 cycles and wrote figures for them."""
    demo = subprocess.Popen([sys.executable, "-m", "beamrig", "demo", "--in-process", "--duration", "30",
                             "--log", str(tmp_path / "demo.mcap")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for line in demo.stdout:
            if line.startswith("demo: "):  # the first line: rate and why; the JIT comes next
                break
        demo.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        out, err = demo.communicate(timeout=60)
    finally:
        demo.kill()
        demo.wait()
    assert demo.returncode == 130 and "interrupted" in err
    assert time.monotonic() - t0 < 10
    assert not (tmp_path / "demo").exists()  # no figures


def test_control_prints_its_summary_and_exits_1_when_its_log_writer_dies(tmp_path, capsys):
    """It ended "error: log writer … failed: [Errno 32] Broken pipe", exit 2, no summary."""
    import json
    import multiprocessing

    from beamrig.cli.main import main
    from tests.rig.live import RIG_CONFIG

    bus, log = unique_bus(), tmp_path / "run.mcap"

    def kill_the_writer():
        """Once the writer has started (it has written the file's head: its start-up alone can
        take seconds on a loaded host) and the loop has logged for a while."""
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end:
            writers = [p for p in multiprocessing.active_children() if p.name == "beamrig-log-writer"]
            if writers and log.exists() and log.stat().st_size > 0:
                time.sleep(1.0)
                os.kill(writers[0].pid, signal.SIGKILL)
                return
            time.sleep(0.05)

    with open_bus(bus) as plant_bus:
        plant = PlantNode(rig_cfg(), plant_bus)
        threads = [threading.Thread(target=plant.run, daemon=True),
                   threading.Thread(target=kill_the_writer, daemon=True)]
        for t in threads:
            t.start()
        try:
            rc = main(["control", "--bus", bus, "--config", str(RIG_CONFIG), "--set", "rig.rate_hz=50",
                       "--set", "rig.collect_window=0.9", "--set", "rig.lockstep=true",
                       "--set", "rig.max_missed_fraction=0.5", "--duration", "3", "--log", str(log), "--json"])
        finally:
            plant.stop()
            threads[0].join(5)
    summary = json.loads(capsys.readouterr().out)
    assert rc == 1 and summary["fault"] is None
    assert "killed by SIGKILL" in summary["log_failure"]
    assert summary["result"] == "degraded" and any("log failed" in r for r in summary["degraded_reasons"])
    assert any("LOG_FAILED" in line for line in summary["events"])


def test_ctrl_c_during_the_figures_interrupts_them_and_the_summary_says_so(monkeypatch, tmp_path):
    """Ctrl-C during the figures was ignored (the loop's safe-stop handler swallowed it)."""
    import beamrig.log.reader
    import beamrig.plots
    from beamrig.cli.demo import _outputs
    from beamrig.rig.session import StopRequest

    def interrupted(contents, outdir):
        raise KeyboardInterrupt

    # every module that binds read_log at import is imported first: one imported while the
    # patch is on would keep the fake for the rest of the session (log info then fails)
    import beamrig.api, beamrig.cli.log, beamrig.cli.report, beamrig.identify.experiment  # noqa: F401, E401
    import beamrig.log.info, beamrig.replay.run, beamrig.study.points  # noqa: F401, E401

    monkeypatch.setattr(beamrig.log.reader, "read_log", lambda path: object())
    monkeypatch.setattr(beamrig.plots, "plot_run", interrupted)
    summary = {"log_failure": None, "running_cycles": 100}
    _outputs(summary, tmp_path / "demo.mcap", tmp_path / "figs", False, StopRequest(interrupt=True))
    assert "interrupted" in summary["figures"] and "interrupted" in summary["report"]
    assert summary["figure_files"] == []


def test_a_demo_whose_log_failed_writes_no_figures_from_a_fragment(tmp_path):
    from beamrig.cli.demo import _outputs
    from beamrig.rig.session import StopRequest

    summary = {"log_failure": "log write failed: No space left on device", "running_cycles": 100}
    _outputs(summary, tmp_path / "demo.mcap", tmp_path / "figs", False, StopRequest())
    assert summary["figures"] == "not written: the log failed" and summary["figure_files"] == []


@pytest.mark.quiet  # wall-clock timing: runs alone under -n 2 (tests/conftest.py)
def test_the_console_summary_shows_the_e2e_losses(capsys):
    """``e2e_lost`` was in the JSON only: a run that lost thousands of frames read as clean."""
    from beamrig.cli.control import print_summary

    # realtime: a lockstep controller waits out each lost reply (55 s for this 2 s run)
    summary, _, _ = run_pair(realtime_cfg(), duration_s=1.0,
                             plant_kwargs={"faults": FaultPlan(drop=0.05, seed=3), "mode": "realtime"})
    assert summary["e2e_lost"] > 0
    print_summary({**summary, "events": []})  # the session adds the event lines
    out = capsys.readouterr().out
    assert f"E2E counters lost {summary['e2e_lost']} repeated {summary['e2e_repeated']}" in out
