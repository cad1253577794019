"""``--live``: a Foxglove WebSocket view of a running demo, fed by the log's writer process."""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from beamrig.log.live_view import LIVE_MAX_RATE_HZ, LiveViewError, parse_address
from beamrig.log.reader import read_log
from beamrig.log.live_schema import LIVE_TOPICS
from beamrig.log.schema import FRAME_DTYPE, STEP_DTYPE, TOPICS

from .client import Received, connect, handshake, receive

RATE = "50"


def _start_demo(tmp_path, *args: str, name: str = "demo") -> tuple[subprocess.Popen, str | None]:
    """A demo subprocess (plant in-process); the live view's URL from its stderr, if any."""
    log = tmp_path / f"{name}.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "beamrig", "demo", "--in-process", "--rate", RATE,
                             "--set", "rig.max_missed_fraction=0.5",  # not a timing test
                             "--log", str(log), "--json", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    url = None
    if "--live" in args:
        for line in proc.stderr:
            m = re.match(r"live view: (ws://\S+)", line)
            if m:
                url = m.group(1)
                break
        assert url, "the demo did not say where its live view is"
    return proc, url


def _finish(proc: subprocess.Popen) -> dict:
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    return json.loads(out)


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_a_live_demo_serves_the_logs_channels_and_the_logged_step_values(tmp_path):
    proc, url = _start_demo(tmp_path, "--duration", "2", "--live", "127.0.0.1:0")
    try:
        got = Received()
        with connect(url, timeout_s=120) as ws:
            handshake(ws, ("/step", "/events", "/can/rx", "/can/tx"), got, timeout_s=120)
            assert ws.subprotocol == "foxglove.sdk.v1"
            receive(ws, got, lambda g: False, timeout_s=120)  # until the run ends and the server closes
    finally:
        summary = _finish(proc)
    assert got.server_info["op"] == "serverInfo" and got.server_info["name"] == "beamrig"
    # exactly the log's channels (topic, schema name, schema encoding and text, message
    # encoding) and the live-only ones
    advertised = {(c["topic"], c["schemaName"], c["schemaEncoding"], c["schema"], c["encoding"])
                  for c in got.channels.values()}
    assert advertised == {tuple(t) for t in TOPICS + LIVE_TOPICS}
    contents = read_log(summary["log"])
    index = {t: i for i, t in enumerate(contents.steps.log_time_ns.tolist())}
    live = got.messages["/step"]
    # decimated to ≤ 50 Hz for live clients: at a 50 Hz loop nearly every step, never more
    assert 0.5 * len(index) <= len(live) <= len(index)
    rows = np.concatenate([np.frombuffer(payload, STEP_DTYPE) for _, payload in live])
    logged = contents.steps.data[[index[t] for t, _ in live]]
    for name in STEP_DTYPE.names:  # every value equal to the MCAP record's (NaN as NaN)
        np.testing.assert_array_equal(rows[name], logged[name], err_msg=name)
    # every cyclic CAN ID the file has shows live at its own rate (here all below the cap):
    # its share is its median rate × the time the client was subscribed (a start-up burst
    # of queued heartbeats is not a rate)
    for direction in ("rx", "tx"):
        frames, live_frames = contents.frames[direction], got.messages[f"/can/{direction}"]
        since = frames.log_time_ns >= live_frames[0][0]
        span_s = (live_frames[-1][0] - live_frames[0][0]) / 1e9
        live_ids = np.array([int(np.frombuffer(p, FRAME_DTYPE)["id"][0]) for _, p in live_frames])
        for can_id in np.unique(frames.data["id"]):
            times = frames.log_time_ns[since & (frames.data["id"] == can_id)]
            if times.size < 10:  # not cyclic (a fault reset, the last heartbeat)
                continue
            rate_hz = min(1e9 / np.median(np.diff(times)), LIVE_MAX_RATE_HZ[f"/can/{direction}"])
            share = min(times.size, rate_hz * span_s)
            assert (live_ids == can_id).sum() == pytest.approx(share, rel=0.2), (direction, hex(can_id))
    names = [json.loads(p)["name"] for _, p in got.messages["/events"]]
    assert "ENABLED" in names


def _slow_client(url: str, stop: threading.Event, connected: threading.Event) -> None:
    """Subscribe to every channel, then never read (a 4 kB receive buffer fills at once)."""
    got = Received()
    with connect(url, timeout_s=120) as ws:
        ws.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        handshake(ws, tuple(t.topic for t in TOPICS), got, timeout_s=120)
        connected.set()
        stop.wait(300)


def _churn(url: str, stop: threading.Event) -> None:
    """Clients that connect, subscribe and disconnect, over and over."""
    while not stop.is_set():
        try:
            with connect(url, timeout_s=5) as ws:
                handshake(ws, ("/step",), Received(), timeout_s=5)
        except (OSError, TimeoutError):
            pass
        time.sleep(0.05)


@pytest.mark.slow
@pytest.mark.quiet  # compares two runs' missed cycles: runs alone under -n 2 (tests/conftest.py)
def test_a_stalled_client_and_client_churn_do_not_change_the_missed_cycle_count(tmp_path):
    baseline = _finish(_start_demo(tmp_path, "--duration", "3", name="baseline")[0])
    proc, url = _start_demo(tmp_path, "--duration", "3", "--live", "127.0.0.1:0", name="live")
    stop, connected = threading.Event(), threading.Event()
    threads = [threading.Thread(target=_slow_client, args=(url, stop, connected), daemon=True),
               threading.Thread(target=_churn, args=(url, stop), daemon=True)]
    for t in threads:
        t.start()
    try:
        assert connected.wait(120)
        live = _finish(proc)
    finally:
        stop.set()
    # counts, not wall time: the live view adds no missed cycles (beyond this busy host's
    # run-to-run scatter of a few; a loop held up by a client would miss hundreds) and no drops
    assert live["missed_cycles"] <= baseline["missed_cycles"] + 3 + 0.02 * baseline["cycles"]
    assert live["log_dropped"] == 0
    steps = read_log(live["log"]).steps.data
    assert steps.size == live["cycles"]  # one /step per cycle run: the log is never decimated


@pytest.mark.parametrize("text, expected", [
    ("8765", ("127.0.0.1", 8765)), ("0.0.0.0:9000", ("0.0.0.0", 9000)),
    ("[::1]:8765", ("::1", 8765)), ("localhost:0", ("localhost", 0))])
def test_live_addresses(text, expected):
    address = parse_address(text)
    assert (address.host, address.port) == expected


@pytest.mark.parametrize("text", ["", "x", "host:", "1:2:3", "65536", "-1", "host:port"])
def test_a_bad_live_address_is_refused(text):
    with pytest.raises(LiveViewError):
        parse_address(text)


def test_a_bad_or_busy_live_address_is_one_error_line_before_anything_runs(tmp_path):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        for live, expect in ((f"127.0.0.1:{port}", "cannot listen"), ("nope:x", "--live")):
            proc = subprocess.run([sys.executable, "-m", "beamrig", "demo", "--in-process",
                                   "--log", str(tmp_path / "x.mcap"), "--live", live],
                                  capture_output=True, text=True, timeout=120)
            assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and expect in proc.stderr
            assert not (tmp_path / "x.mcap").exists()


def test_control_live_needs_a_log():
    proc = subprocess.run([sys.executable, "-m", "beamrig", "control", "--bus", "virtual:x",
                           "--live", "0", "--duration", "0.1"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "--live needs --log" in proc.stderr


def test_decimation_rates_are_at_least_foxgloves_plot_rate():
    assert set(LIVE_MAX_RATE_HZ) <= {t.topic for t in TOPICS}
    assert min(LIVE_MAX_RATE_HZ.values()) >= 20


def test_a_live_view_that_cannot_start_leaves_no_log_file(tmp_path):
    """The writer process starts the server before the file: a port taken after the
    command's check fails the start, naming the port, with no file left behind."""
    from beamrig.log.live_view import LiveAddress
    from beamrig.log.writer import LogWriter

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        path = tmp_path / "x.mcap"
        with pytest.raises(OSError, match=str(port)):
            LogWriter(path, {"x": 1}, live=LiveAddress("127.0.0.1", port))
    assert not path.exists()


@pytest.mark.long  # a fresh process importing the live view: ≈ 11 s here
def test_a_client_sending_garbage_does_not_flood_the_console():
    """The SDK logs one "Invalid message" line per bad client frame: rate-limited (issue 28)."""
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent("""
        import time
        from beamrig.log.live_view import LiveAddress, LiveServer
        from tests.live.client import connect
        server = LiveServer(LiveAddress("127.0.0.1", 0))
        with connect(f"ws://127.0.0.1:{server.port}") as ws:
            for i in range(200):
                ws.send(f"garbage {i}")
            time.sleep(0.5)
        server.close()
    """)
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60,
                         cwd=str(__import__("pathlib").Path(__file__).resolve().parents[2]))
    assert run.returncode == 0, run.stderr
    lines = [line for line in run.stderr.splitlines() if "Invalid message" in line]
    assert 1 <= len(lines) <= 3  # it printed all 200
