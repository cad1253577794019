"""Live decimation that does not lie: every CAN ID at its own rate, ``/step`` windows
sent as envelope and batch so a 41 Hz mode on a 1 kHz loop shows at 41 Hz."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from beamrig.log.live_schema import ENVELOPE_DTYPE, LIVE_TOPICS, decode_batch
from beamrig.log.live_view import LIVE_MAX_RATE_HZ, SUBPROTOCOLS, LiveAddress, LiveServer
from beamrig.log.schema import (CDR_HEADER, FRAME_DTYPE, FRAME_STRUCT, STEP_DTYPE, STEP_NAMES,
                                STEP_STRUCT, TOPIC_ID, StepRecord)

from .client import Received, connect, handshake, receive

pytestmark = pytest.mark.quiet  # wall-clock timing: runs alone under the default run's -n 2 (tests/conftest.py)

RATE_HZ, SECONDS, TONE_HZ = 1000, 5, 41.0
T0_NS = 1_700_000_000_000_000_000


def _step(cycle: int, w0: float) -> bytes:
    values = dict.fromkeys(STEP_NAMES, 0)
    values.update(cycle=cycle, t=cycle / RATE_HZ, w0_m=w0, u_n=-2 * w0, wt0_mps=float("nan"))
    return STEP_STRUCT.pack(CDR_HEADER, *StepRecord(**values))


def _frame(can_id: int) -> bytes:
    return FRAME_STRUCT.pack(CDR_HEADER, 0, 0, 1, b"\0", can_id, False, False, False, 8, b"\1" * 8)


def _serve(topics: tuple[str, ...], publish, until=None) -> Received:
    """A LiveServer with one subscribed client; ``publish(server)`` then close; what it got.

    ``until(got)``: wait (at most 60 s) for the client to have it before closing: stopping the
    server drops what its queue still holds (a loaded host lost the last 3 windows so)."""
    got, ready = Received(), threading.Event()
    with LiveServer(LiveAddress("127.0.0.1", 0)) as server:
        def client():
            with connect(f"ws://127.0.0.1:{server.port}", timeout_s=60) as ws:
                handshake(ws, topics, got, timeout_s=60)
                ready.set()
                receive(ws, got, lambda g: False, timeout_s=120)

        thread = threading.Thread(target=client, daemon=True)
        thread.start()
        assert ready.wait(60) and server.subscribed.wait(60)
        threading.Event().wait(0.3)  # the subscribe op reaches every channel
        publish(server)
        server.flush()  # the last window has no next one to send it
        deadline = time.monotonic() + 60
        while until is not None and not until(got) and time.monotonic() < deadline:
            time.sleep(0.05)
    thread.join(120)
    return got


def test_a_41_hz_tone_on_a_1_khz_step_peaks_at_41_hz_for_a_live_client():
    n = RATE_HZ * SECONDS
    t = np.arange(n) / RATE_HZ
    tone = np.sin(2 * np.pi * TONE_HZ * t)

    def publish(server):
        for k in range(n):
            server.publish(TOPIC_ID["/step"], T0_NS + k * 1_000_000, _step(k, tone[k]))

    def complete(got):
        return sum(decode_batch(p)["cycle"].size for _, p in list(got.messages.get("/live/step_batch", []))) >= n

    got = _serve(("/step", "/live/step_envelope", "/live/step_batch"), publish, until=complete)
    batch = [decode_batch(p) for _, p in got.messages["/live/step_batch"]]
    cycles = np.concatenate([b["cycle"] for b in batch])
    w0 = np.concatenate([b["w0_m"] for b in batch])
    np.testing.assert_array_equal(cycles, np.arange(n))  # every sample, in order
    np.testing.assert_array_equal(w0, tone)
    assert np.isnan(np.concatenate([b["wt0_mps"] for b in batch])).all()

    def peak_hz(x, rate):
        spectrum = np.abs(np.fft.rfft(x - x.mean()))
        return np.fft.rfftfreq(x.size, 1 / rate)[np.argmax(spectrum)]

    assert peak_hz(w0, RATE_HZ) == pytest.approx(TONE_HZ, abs=1.0)
    # what a one-sample-per-window client sees (the live /step): the alias, far from 41 Hz
    decimated = np.array([np.frombuffer(p, STEP_DTYPE)["w0_m"][0] for _, p in got.messages["/step"]])
    assert decimated.size == pytest.approx(SECONDS * LIVE_MAX_RATE_HZ["/step"], rel=0.02)
    assert abs(peak_hz(decimated, LIVE_MAX_RATE_HZ["/step"]) - TONE_HZ) > 20
    # the envelope keeps the swing: each 20 ms window spans most of ±1
    env = np.concatenate([np.frombuffer(p, ENVELOPE_DTYPE) for _, p in got.messages["/live/step_envelope"]])
    assert env["samples"].sum() == n
    assert (env["w0_m_max"] - env["w0_m_min"] > 1.5).all()
    np.testing.assert_allclose(env["u_n_min"], -2 * env["w0_m_max"])
    assert np.isnan(env["wt0_mps_mean"]).all()


def test_each_cyclic_can_id_shows_at_its_own_rate_up_to_the_cap():
    """1 kHz tip sensor, encoder and drive status, a 24 Hz heartbeat, all on /can/rx."""
    cap = LIVE_MAX_RATE_HZ["/can/rx"]
    rates = {0x181: 1000, 0x182: 1000, 0x183: 1000, 0x701: 24}
    events = sorted((T0_NS + round(k * 1e9 / rate) + i * 1000, can_id)
                    for i, (can_id, rate) in enumerate(rates.items())
                    for k in range(rate * SECONDS))

    def publish(server):  # paced (2 s for the 5 s): the SDK's queue of 1024 must not overflow
        next_pause = T0_NS
        for log_time, can_id in events:
            if log_time >= next_pause:
                time.sleep(0.02)
                next_pause += 50_000_000
            server.publish(TOPIC_ID["/can/rx"], log_time, _frame(can_id))

    got = _serve(("/can/rx",), publish)
    ids = [int(np.frombuffer(p, FRAME_DTYPE)["id"][0]) for _, p in got.messages["/can/rx"]]
    for can_id, rate in rates.items():
        share = min(rate, cap) * SECONDS
        assert ids.count(can_id) == pytest.approx(share, rel=0.2), hex(can_id)


def test_the_live_only_channels_are_never_log_topics():
    assert not {t.topic for t in LIVE_TOPICS} & set(TOPIC_ID)
    assert ENVELOPE_DTYPE.names[0] == "samples"
    assert {f"{n}_{s}" for n in STEP_NAMES for s in ("min", "max", "mean")} == set(ENVELOPE_DTYPE.names[1:])


@pytest.mark.parametrize("offered, accepted", [
    (["foxglove.sdk.v1"], True), (["foxglove.sdk.v1.1"], True), (["foxglove.websocket.v1"], False)])
def test_the_subprotocol_names_the_docs_state(offered, accepted):
    """What the docs say about subprotocols, checked against the SDK in use: the legacy
    name alone is refused (HTTP 400); if an SDK update accepts it, the docs must change."""
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect as ws_connect

    assert set(SUBPROTOCOLS) >= {o for o in offered if accepted}
    with LiveServer(LiveAddress("127.0.0.1", 0)) as server:
        url = f"ws://127.0.0.1:{server.port}"
        if accepted:
            with ws_connect(url, subprotocols=offered, open_timeout=10) as ws:
                assert ws.subprotocol == offered[0]
        else:
            with pytest.raises(InvalidStatus, match="400"):
                ws_connect(url, subprotocols=offered, open_timeout=10)
