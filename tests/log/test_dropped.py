"""When the writer stalls or dies, the loop's calls return at once and drops are counted."""

from __future__ import annotations

import os
import signal
import time

import pytest

from beamrig.log.reader import read_log
from beamrig.log.schema import DROPPED_EVENT, STEP_NAMES, parse_dropped
from beamrig.log.writer import LogWriter

pytestmark = pytest.mark.quiet  # wall-clock timing: runs alone under the default run's -n 2 (tests/conftest.py)

FIELDS = dict.fromkeys(STEP_NAMES, 0)


def _log_steps(log: LogWriter, first: int, count: int, t0: int, pace_s: float = 0.0) -> float:
    """Log ``count`` steps 1 ms apart in log time; returns the slowest call [s]."""
    slowest = 0.0
    for k in range(first, first + count):
        time.sleep(pace_s)
        start = time.perf_counter()
        log.step(t0 + k * 1_000_000, **{**FIELDS, "cycle": k})
        slowest = max(slowest, time.perf_counter() - start)
    return slowest


def _drained(log: LogWriter, timeout_s: float = 120.0) -> None:
    """Wait (on a condition, not a guess of the machine's speed) until the writer process
    has freed every published slot."""
    deadline = time.monotonic() + timeout_s
    while log._words[0] < log._published:
        assert time.monotonic() < deadline, "the writer process did not drain the ring"
        time.sleep(0.005)


def test_stalled_writer_drops_and_counts(tmp_path):
    path = tmp_path / "stalled.mcap"
    # 4 slots of 4 KiB ≈ 4 × 30 steps: a stalled writer fills the ring quickly.
    with LogWriter(path, {}, ring_bytes=16 << 10, slot_bytes=4 << 10,
                   batch_period_s=0.005) as log:
        t0 = time.monotonic_ns()
        os.kill(log.writer_pid, signal.SIGSTOP)
        try:
            slowest = _log_steps(log, 0, 2000, t0)
            assert log.dropped > 1500
            assert log.logged + log.dropped == 2000
        finally:
            os.kill(log.writer_pid, signal.SIGCONT)
        assert slowest < 0.5  # never waits for the writer (a stalled writer would hang it)
        for first in range(2000, 2100, 20):  # 20 steps fit in one slot: no drop once drained
            _drained(log)
            _log_steps(log, first, 20, t0)
            log._handoff(time.monotonic_ns())
        dropped, logged = log.dropped, log.logged
    contents = read_log(path)
    cycles = contents.steps.data["cycle"]
    assert len(cycles) == logged and logged + dropped == 2100
    assert list(cycles[-100:]) == list(range(2000, 2100))  # logging resumed after the stall
    assert contents.dropped == dropped
    assert contents.metadata["beamrig.close"]["dropped_messages"] == str(dropped)
    reported = [parse_dropped(e.message) for e in contents.events if e.name == DROPPED_EVENT]
    assert reported and reported[-1] == dropped and all(e.level == "warning" for e in contents.events)


def test_dead_writer_never_raises_on_the_loop_thread(tmp_path):
    log = LogWriter(tmp_path / "dead.mcap", {}, batch_period_s=0.005)
    t0 = time.monotonic_ns()
    _log_steps(log, 0, 50, t0)
    os.kill(log.writer_pid, signal.SIGKILL)
    log._process.join(5)
    _log_steps(log, 50, 500, t0)  # every hand-off fails: counted, not raised
    assert not log.writer_alive
    assert log.dropped > 0 and log.logged + log.dropped == 550
    assert "killed by SIGKILL" in log.failure  # named, and close() reports it there, not by raising
    log.close()
    log.close()  # idempotent
    log.step(**FIELDS)  # after close: dropped, no crash
    assert log.dropped + log.logged == 551


def test_step_field_errors_are_clear(tmp_path):
    with LogWriter(tmp_path / "fields.mcap", {}) as log:
        with pytest.raises(TypeError, match="unknown: \\['bogus'\\]"):
            log.step(**FIELDS, bogus=1.0)
        with pytest.raises(TypeError, match="cycle"):
            log.step(**{k: v for k, v in FIELDS.items() if k != "cycle"}, w0_extra=0)
        with pytest.raises(TypeError):
            log.step(**{**FIELDS, "tip_status": 300})  # uint8 out of range
        with pytest.raises(TypeError, match="shape_x"):
            import numpy as np
            log.shape(np.zeros(3))
        log.step(**FIELDS)
        assert log.logged == 1
    assert len(read_log(tmp_path / "fields.mcap").steps) == 1
