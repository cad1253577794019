"""``/operator/stop``: a Foxglove client ends a live run as Ctrl-C does; with
``--live-token`` only a client that presented the token can (issue 25 item 2)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time

import numpy as np
import pytest

from beamrig.log.operator import STOP_TOPIC, TOKEN_TOPIC, connected_peers
from beamrig.log.reader import read_log

from .client import Received, connect, handshake, publish, receive

pytestmark = pytest.mark.quiet  # wall-clock timing: runs alone under the default run's -n 2 (tests/conftest.py)

TOKEN = "s3cret-operator-token"


def _start(tmp_path, *args: str) -> tuple[subprocess.Popen, str, list[str]]:
    """A 60 s demo (50 Hz) with a live view; its URL and the stderr lines before it."""
    proc = subprocess.Popen([sys.executable, "-m", "beamrig", "demo", "--in-process", "--rate", "50",
                             "--duration", "60", "--log", str(tmp_path / "run.mcap"), "--json",
                             # this busy host's missed cycles are not what is tested: exit 0 as Ctrl-C
                             "--set", "rig.max_missed_fraction=0.5", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if m := re.match(r"live view: (ws://\S+)", line):
            return proc, m.group(1), lines
    proc.kill()
    raise AssertionError("no live view: " + "".join(lines))


def _running(url: str, got: Received) -> None:
    """Wait until the run is past ENABLED (its /step phase 1: the law is on)."""
    with connect(url, timeout_s=120) as ws:
        handshake(ws, ("/step",), got, timeout_s=120)
        receive(ws, got, lambda g: any(np.frombuffer(p, "u1", 1, 4 + 8 * 12 + 3)[0] == 1
                                       for _, p in g.messages.get("/step", [])[-5:]), timeout_s=120)


def _events(log) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for e in read_log(log).events:
        out.setdefault(e.name, []).append(e.message)
    return out


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_a_loopback_client_stops_the_run_as_ctrl_c_does(tmp_path):
    proc, url, lines = _start(tmp_path, "--live", "127.0.0.1:0")
    assert any(STOP_TOPIC in line for line in lines)
    try:
        got = Received()
        with connect(url, timeout_s=120) as ws:
            handshake(ws, ("/step",), got, timeout_s=120)
            assert "clientPublish" in got.server_info["capabilities"]
            receive(ws, got, lambda g: len(g.messages.get("/step", [])) > 60, timeout_s=120)
            publish(ws, 1, STOP_TOPIC, {"reason": "test"})
            t_sent = time.monotonic()
            out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    summary = json.loads(out)
    assert time.monotonic() - t_sent < 30  # long before its 60 s
    assert summary["stopped_by"].startswith("client ") and "127.0.0.1:" in summary["stopped_by"]
    assert summary["fault"] is None
    contents = read_log(summary["log"])
    assert contents.clean and contents.close_reason == "closed"
    events = _events(summary["log"])
    assert len(events["OPERATOR_STOP"]) == 1 and "127.0.0.1:" in events["OPERATOR_STOP"][0]
    steps = contents.steps.data
    assert steps["phase"][-1] == 2 and steps["u_n"][-1] == 0.0  # stopping, zero force
    assert events["STOP"] == ["stop requested"]  # the loop's own stop: what Ctrl-C logs too


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_with_a_token_only_a_client_that_presented_it_can_stop(tmp_path):
    token_file = tmp_path / "token"
    token_file.write_text(TOKEN + "\n")
    proc, url, _ = _start(tmp_path, "--live", "127.0.0.1:0", "--live-token", str(token_file))
    try:
        with connect(url, timeout_s=120) as ws:
            handshake(ws, ("/step",), Received(), timeout_s=120)
            publish(ws, 1, STOP_TOPIC, {})  # no token
            publish(ws, 2, TOKEN_TOPIC, {"token": "wrong-token-123"})
            publish(ws, 3, STOP_TOPIC, {})  # a wrong token
            time.sleep(2.0)
            assert proc.poll() is None, "a client without the token stopped the run"
        with connect(url, timeout_s=120) as ws:
            handshake(ws, ("/step",), Received(), timeout_s=120)
            publish(ws, 1, TOKEN_TOPIC, {"token": TOKEN})
            publish(ws, 2, STOP_TOPIC, {})
            out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    events = _events(json.loads(out)["log"])
    assert len(events["OPERATOR_REFUSED"]) == 2 and all("no valid token" in m for m in events["OPERATOR_REFUSED"])
    assert [m.split(":")[0] for m in events["OPERATOR_TOKEN"]] == ["wrong token", "token accepted"]
    assert len(events["OPERATOR_STOP"]) == 1


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_off_loopback_without_a_token_nothing_can_be_stopped(tmp_path):
    proc, url, lines = _start(tmp_path, "--live", "0.0.0.0:0", "--duration", "3")
    url = url.replace("0.0.0.0", "127.0.0.1")
    assert any("is not offered" in line for line in lines)
    try:
        got = Received()
        with connect(url, timeout_s=120) as ws:
            handshake(ws, ("/step",), got, timeout_s=120)
            assert "clientPublish" not in got.server_info["capabilities"]
            publish(ws, 1, STOP_TOPIC, {})
            out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    summary = json.loads(out)
    assert "stopped_by" not in summary and "OPERATOR_STOP" not in _events(summary["log"])
    assert "DONE" in _events(summary["log"])  # it ran to its duration


def test_a_token_without_a_live_view_or_on_replay_is_refused(tmp_path):
    token_file = tmp_path / "token"
    token_file.write_text(TOKEN)
    for args in (["demo", "--in-process", "--live-token", str(token_file), "--log", str(tmp_path / "x.mcap")],
                 ["demo", "--in-process", "--live", "0", "--live-token", str(tmp_path / "none"),
                  "--log", str(tmp_path / "y.mcap")]):
        proc = subprocess.run([sys.executable, "-m", "beamrig", *args], capture_output=True, text=True,
                              timeout=120)
        assert proc.returncode == 2 and "--live-token" in proc.stderr, proc.stderr


def test_connected_peers_reads_proc_net_tcp(tmp_path):
    (tmp_path / "tcp").write_text(
        "  sl  local_address rem_address   st\n"
        "   0: 0100007F:22B8 0100007F:C350 01 0\n"   # 127.0.0.1:8888 ← 127.0.0.1:50000, established
        "   1: 0100007F:22B8 00000000:0000 0A 0\n"   # listening
        "   2: 0100007F:1F90 0200A8C0:D431 01 0\n")  # another port
    (tmp_path / "tcp6").write_text(
        "  sl  local_address rem_address   st\n"
        "   0: 00000000000000000000000000000000:22B8 0000000000000000FFFF00000B01A8C0:9C40 01 0\n")
    assert connected_peers(0x22B8, tmp_path) == ["127.0.0.1:50000", "192.168.1.11:40000"]
