"""A verdict that means it (issue 28, item 3): ``result: ok`` only for a run that was."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from beamrig.rig.verdict import judge

OK = {"fault": None, "cycles": 1000, "missed_cycles": 0, "missed_cycle_fraction": 0.0, "overruns": 0,
      "log_failure": None, "plant": {"energy_initial": 1.0, "energy_final": 0.1}}


def test_a_clean_run_is_ok():
    verdict = judge(OK, 0.01)
    assert verdict.ok and verdict.line() == "result: ok" and verdict.exit_status == 0


@pytest.mark.parametrize("change, reason", [
    ({"fault": "SENSOR_TIMEOUT", "fault_message": "no frames"}, "FAULT SENSOR_TIMEOUT: no frames"),
    ({"missed_cycles": 20, "missed_cycle_fraction": 20 / 1020}, "missed 20 cycles (1.96%"),
    ({"overruns": 10}, "10 of 1000 cycles overran (1.00%"),  # at the limit: not below it
    ({"held_samples": 10}, "10 of 1000 cycles ran on a held sample, their tip and encoder replies late or lost "
                           "(1.00%"),  # late replies are no fault (rig/intake.py): a run full of them is this
    ({"plant": {"energy_initial": 0.0247, "energy_final": 0.0699}}, "the plant's energy grew"),
    ({"log_failure": "log write failed: No space left on device"}, "log failed: log write failed"),
])
def test_each_way_to_fail_is_degraded_with_its_reason(change, reason):
    verdict = judge({**OK, **change}, 0.01)
    assert not verdict.ok and verdict.exit_status == 1
    assert verdict.line().startswith("result: degraded: ") and reason in verdict.line()


def test_below_the_limit_is_ok_and_the_limit_is_the_configs():
    few = {**OK, "overruns": 9, "missed_cycles": 9, "missed_cycle_fraction": 9 / 1009, "held_samples": 9}
    assert judge(few, 0.01).ok
    assert not judge(few, 0.005).ok


def test_a_run_without_a_known_plant_is_judged_without_its_energy():
    assert judge({**OK, "plant": None}, 0.01).ok


@pytest.mark.slow
def test_a_demo_far_above_what_the_host_can_run_is_degraded(tmp_path):
    """demo --rate 20000: a million missed cycles, every cycle overran, and "result: ok"."""
    run = subprocess.run([sys.executable, "-m", "beamrig", "demo", "--in-process", "--rate", "20000",
                          "--duration", "0.5", "--log", str(tmp_path / "fast.mcap"), "--json"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 1, run.stderr
    summary = json.loads(run.stdout)
    assert summary["fault"] is None and summary["result"] == "degraded"
    assert any("overran" in r or "missed" in r for r in summary["degraded_reasons"])


def _simulate(config: str, *sets: str) -> subprocess.CompletedProcess:
    args = [a for s in sets for a in ("--set", s)]
    return subprocess.run([sys.executable, "-m", "beamrig", "simulate", config, *args, "--json"],
                          capture_output=True, text=True, timeout=300)


def test_an_offline_simulation_whose_energy_grew_is_degraded():
    """``simulate`` said nothing when the loop did not damp: a 30 ms actuator delay makes the
    strip's loop unstable (energy 2.0e-8 -> 9.5e-5 in 5 s, energy scheme)."""
    unstable = _simulate("embedded:aluminium-strip", "plant.actuator.delay_s=0.03")
    assert unstable.returncode == 1, unstable.stderr
    summary = json.loads(unstable.stdout)
    assert summary["result"] == "degraded" and summary["scheme"] == "energy"
    assert summary["degraded_reasons"][0].startswith("the plant's energy grew")
    damped = _simulate("embedded:aluminium-strip")
    assert damped.returncode == 0 and json.loads(damped.stdout)["result"] == "ok"
    # the paper scheme gains energy by itself (3.9 % in the first 0.3), open loop is not the
    # law's: neither is judged
    for sets in (["time.duration=0.3"], ["sim.base=free"]):
        run = _simulate("embedded:paper", *sets)
        assert run.returncode == 0 and json.loads(run.stdout)["result"] == "ok", sets
