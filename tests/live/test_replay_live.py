"""``replay --live --speed X``: a recorded run streamed to Foxglove with its own channels."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from beamrig.log.live_view import LiveViewError, stream_log
from beamrig.log.live_schema import LIVE_TOPICS, decode_batch
from beamrig.log.reader import read_log
from beamrig.log.schema import TOPIC_ID, TOPICS

from .client import Received, connect, handshake, receive


@pytest.fixture(scope="module")
def demo_log(tmp_path_factory):
    log = tmp_path_factory.mktemp("live") / "demo.mcap"
    proc = subprocess.run([sys.executable, "-m", "beamrig", "demo", "--in-process", "--rate", "50",
                           "--set", "rig.max_missed_fraction=0.5", "--duration", "1", "--log", str(log), "--json"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return log


class _Recorder:
    def __init__(self, clock: list[float]) -> None:
        self.clock, self.sent = clock, []

    def publish(self, topic, log_time, payload) -> None:
        self.sent.append((self.clock[0], topic, log_time, payload))

    def flush(self) -> None:
        pass


@pytest.mark.parametrize("speed", [1.0, 4.0])
def test_stream_log_paces_every_message_by_log_time_over_speed(demo_log, speed):
    now = [100.0]
    server = _Recorder(now)

    def sleep(s):
        assert s > 0
        now[0] += s

    count = stream_log(demo_log, server, speed, clock=lambda: now[0], sleep=sleep)
    contents = read_log(demo_log)
    assert count == sum(contents.counts.values()) == len(server.sent)
    t0 = server.sent[0][2]
    for sent_at, _, log_time, _ in server.sent:  # on schedule, or at once when already late
        assert sent_at >= 100.0 + (log_time - t0) / 1e9 / speed - 1e-9
    span = (max(s[2] for s in server.sent) - t0) / 1e9
    assert now[0] - 100.0 == pytest.approx(span / speed, rel=1e-6)
    steps = [p for _, topic, _, p in server.sent if topic == TOPIC_ID["/step"]]
    assert b"".join(steps) == b"".join(r.tobytes() for r in contents.steps.data)  # the log's bytes


def test_stream_log_refuses_a_bad_speed(demo_log):
    with pytest.raises(LiveViewError):
        stream_log(demo_log, _Recorder([0.0]), 0.0)


def test_replay_live_streams_the_logged_channels_once_a_client_subscribes(demo_log):
    proc = subprocess.Popen([sys.executable, "-m", "beamrig", "replay", str(demo_log), "--json",
                             "--live", "0", "--speed", "20"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        for line in proc.stderr:
            if m := re.match(r"live view: (ws://\S+)", line):
                url = m.group(1)
                break
        assert url
        got = Received()
        with connect(url, timeout_s=120) as ws:
            handshake(ws, tuple(t.topic for t in TOPICS + LIVE_TOPICS), got, timeout_s=120)
            receive(ws, got, lambda g: False, timeout_s=120)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert json.loads(out)["max_abs_command_diff"] == 0.0
    contents = read_log(demo_log)
    assert {(c["topic"], c["schemaName"], c["encoding"]) for c in got.channels.values()} == \
        {(t.topic, t.schema_name, t.message_encoding) for t in TOPICS + LIVE_TOPICS}
    # rare channels in full, the config first; /step a (decimated) subset with the logged bytes
    assert [json.loads(p)["name"] for _, p in got.messages["/events"]] == [e.name for e in contents.events]
    assert json.loads(got.messages["/config"][0][1]) == contents.config
    logged = dict(zip(contents.steps.log_time_ns.tolist(), (r.tobytes() for r in contents.steps.data)))
    live = got.messages["/step"]
    assert len(live) >= 0.5 * len(logged)
    assert all(logged[t] == p for t, p in live)
    assert np.all(np.diff([t for t, _ in live]) > 0)
    # the live-only batch carries every logged /step sample from its first on, in order (the
    # SDK subscribes a client's channels one by one: the first window may precede the batch's)
    batch = [decode_batch(p) for _, p in got.messages["/live/step_batch"]]
    cycles = np.concatenate([b["cycle"] for b in batch])
    first = int(np.searchsorted(contents.steps.data["cycle"], cycles[0]))
    assert first <= 5
    np.testing.assert_array_equal(cycles, contents.steps.data["cycle"][first:])
    np.testing.assert_array_equal(np.concatenate([b["u_n"] for b in batch]),
                                  contents.steps.data["u_n"][first:])
