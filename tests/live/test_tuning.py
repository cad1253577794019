"""``--allow-tuning``: Foxglove parameters for the bounded gains, applied at a cycle
boundary, logged, and replayed exactly (issue 25 item 1)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from beamrig.log.operator import STOP_TOPIC, TOKEN_TOPIC
from beamrig.log.reader import read_log
from beamrig.replay import replay
from beamrig.rig.tuning import parse_tuned

from .client import Received, connect, handshake, parameters, publish, receive
from .test_operator_stop import TOKEN, _events, _start

BOUNDS = "rig.tuning.c1=[1.0, 3.0]"  # paper-observer: c1 = 1.75


def _get(ws, got, n: int) -> dict:
    return {p["name"]: p["value"] for p in parameters(ws, got, {"op": "getParameters", "id": f"get-{n}",
                                                                "parameterNames": ["control.c1"]})}


def _set(ws, got, n: int, value) -> dict:
    return {p["name"]: p["value"] for p in parameters(ws, got, {
        "op": "setParameters", "id": f"set-{n}", "parameters": [{"name": "control.c1", "value": value}]})}


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_a_client_tunes_c1_within_its_bounds_and_replay_applies_it_exactly(tmp_path):
    proc, url, lines = _start(tmp_path, "--live", "127.0.0.1:0", "--allow-tuning", "--set", BOUNDS)
    assert any("tunable control.c1 in [1, 3]" in line for line in lines)
    try:
        got = Received()
        with connect(url, timeout_s=120) as ws:
            handshake(ws, ("/step",), got, timeout_s=120)
            assert "parameters" in got.server_info["capabilities"]
            assert _get(ws, got, 1) == {"control.c1": 1.75}
            receive(ws, got, lambda g: len(g.messages.get("/step", [])) > 80, timeout_s=120)
            assert _set(ws, got, 1, 2.5) == {"control.c1": 2.5}
            assert _set(ws, got, 2, 9.0) == {"control.c1": 2.5}  # outside [1, 3]: refused
            assert _get(ws, got, 2) == {"control.c1": 2.5}
            receive(ws, got, lambda g: len(g.messages["/step"]) > 160, timeout_s=120)
            publish(ws, 1, STOP_TOPIC, {})
            out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    summary = json.loads(out)
    [tuned] = summary["tuned"]
    assert (tuned["key"], tuned["old"], tuned["new"]) == ("control.c1", 1.75, 2.5)
    assert tuned["client"].startswith("client ")
    events = _events(summary["log"])
    key, value, cycle = parse_tuned(events["TUNED"][0])
    assert (key, value, cycle) == ("control.c1", 2.5, tuned["cycle"]) and "127.0.0.1:" in events["TUNED"][0]
    assert len(events["TUNE_REQUEST"]) == 1
    assert any("9.0 is outside [1, 3]" in m for m in events["OPERATOR_REFUSED"])
    steps = read_log(summary["log"]).steps.data
    assert steps["cycle"][0] < cycle < steps["cycle"][-1]
    exact = replay(summary["log"])  # applies the logged change at its cycle
    assert exact.consistent and exact.max_abs_command_diff == 0.0
    contents = read_log(summary["log"])
    contents.events[:] = [e for e in contents.events if e.name != "TUNED"]
    untuned = replay(contents)  # without the change the logged commands are not reproduced
    assert untuned.max_abs_command_diff > 0 and not untuned.consistent


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_without_allow_tuning_nothing_is_writable(tmp_path):
    proc, url, _ = _start(tmp_path, "--live", "127.0.0.1:0", "--set", BOUNDS, "--duration", "3")
    try:
        got = Received()
        with connect(url, timeout_s=120) as ws:
            handshake(ws, ("/step",), got, timeout_s=120)
            assert "parameters" not in got.server_info["capabilities"]
            ws.send(json.dumps({"op": "setParameters", "id": "s", "parameters": [
                {"name": "control.c1", "value": 2.5}]}))
            out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    summary = json.loads(out)
    assert summary["tuned"] == [] and "TUNED" not in _events(summary["log"])


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_with_a_token_a_client_without_it_cannot_tune(tmp_path):
    token_file = tmp_path / "token"
    token_file.write_text(TOKEN)
    proc, url, _ = _start(tmp_path, "--live", "127.0.0.1:0", "--allow-tuning", "--set", BOUNDS,
                          "--live-token", str(token_file))
    try:
        got = Received()
        with connect(url, timeout_s=120) as ws:
            handshake(ws, ("/step",), got, timeout_s=120)
            assert _set(ws, got, 1, 2.5) == {"control.c1": 1.75}  # no token: refused
            publish(ws, 1, TOKEN_TOPIC, {"token": TOKEN})
            receive(ws, got, lambda g: False, timeout_s=1.0)
            assert _set(ws, got, 2, 2.0) == {"control.c1": 2.0}
            publish(ws, 2, STOP_TOPIC, {})
            out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    summary = json.loads(out)
    assert proc.returncode == 0, (summary.get("degraded_reasons"), err)
    assert [t["new"] for t in summary["tuned"]] == [2.0]
    events = _events(summary["log"])
    assert any("no valid token" in m for m in events.get("OPERATOR_REFUSED", [])), sorted(events.items())[:3]


@pytest.mark.parametrize("args, expect", [
    (["--live", "0.0.0.0:0", "--allow-tuning", "--set", BOUNDS], "needs --live-token"),
    (["--live", "127.0.0.1:0", "--allow-tuning"], "bounds no gain"),
    (["--allow-tuning", "--set", BOUNDS], "--allow-tuning needs --live"),
    (["--live", "0", "--allow-tuning", "--set", "rig.tuning.c1=[2.0, 3.0]"], "rig.tuning.c1")])
def test_tuning_that_cannot_be_offered_safely_is_refused_before_the_run(tmp_path, args, expect):
    proc = subprocess.run([sys.executable, "-m", "beamrig", "demo", "--in-process", "--log",
                           str(tmp_path / "x.mcap"), *args], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and expect in proc.stderr, proc.stderr
    assert not (tmp_path / "x.mcap").exists()
