"""A run killed with SIGKILL keeps all but its last ≤ 0.25 s."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from mcap.reader import NonSeekingReader

from beamrig.log.reader import read_log, recover

pytestmark = pytest.mark.slow

RUN_S = 2.0
MAX_LOSS_S = 0.25

# A 1 kHz logging loop that runs until it is killed.
_SCRIPT = textwrap.dedent("""
    import sys, time
    from beamrig.log.schema import STEP_NAMES
    from beamrig.log.writer import LogWriter

    if __name__ == "__main__":
        log = LogWriter(sys.argv[1], {"crash": True})
        print(log.writer_pid, flush=True)
        fields = dict.fromkeys(STEP_NAMES, 0)
        deadline, k = time.monotonic(), 0
        while True:
            deadline += 1e-3
            time.sleep(max(0.0, deadline - time.monotonic()))
            fields["cycle"] = k
            log.step(**fields)
            k += 1
""")


def _run_and_kill(path, kill_writer: bool) -> int:
    """Start the loop, let it log RUN_S, SIGKILL it (and its writer); returns kill time (ns)."""
    proc = subprocess.Popen([sys.executable, "-c", _SCRIPT, str(path)], stdout=subprocess.PIPE,
                            text=True)
    try:
        writer_pid = int(proc.stdout.readline())
        time.sleep(RUN_S)
        if kill_writer:
            os.kill(writer_pid, signal.SIGKILL)
        killed_ns = time.time_ns()
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        proc.kill()
        proc.stdout.close()
    if not kill_writer:  # the writer notices its parent died and finishes the file
        for _ in range(100):
            try:
                os.kill(writer_pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.05)
    return killed_ns


def _step_times_ns(path) -> list[int]:
    """Log times of every complete /step record, read the way a truncated file allows."""
    times = []
    with open(path, "rb") as f:
        try:
            for _, channel, message in NonSeekingReader(f).iter_messages(log_time_order=False):
                if channel.topic == "/step":
                    times.append(message.log_time)
        except Exception:  # noqa: BLE001 - a truncated tail ends the iteration with an error
            pass
    return times


def test_sigkill_of_loop_and_writer_loses_at_most_a_quarter_second(tmp_path):
    path = tmp_path / "killed.mcap"
    killed_ns = _run_and_kill(path, kill_writer=True)
    times = _step_times_ns(path)
    assert times, "nothing recovered"
    run_s = (killed_ns - times[0]) / 1e9
    recovered_s = (times[-1] - times[0]) / 1e9
    assert run_s > 0.8 * RUN_S
    assert recovered_s >= run_s - MAX_LOSS_S, (recovered_s, run_s)

    contents = read_log(path)
    assert not contents.clean and contents.stopped_because is not None
    assert contents.close_reason is None
    assert len(contents.steps) == len(times)
    assert contents.config == {"crash": True}

    fixed = recover(path, tmp_path / "fixed.mcap")
    assert fixed.clean and len(fixed.steps) == len(times)
    assert fixed.metadata["beamrig.recovery"]["source_clean"] == "False"


def test_sigkill_of_the_loop_alone_leaves_a_clean_log(tmp_path):
    path = tmp_path / "orphaned.mcap"
    killed_ns = _run_and_kill(path, kill_writer=False)
    contents = read_log(path)
    assert contents.clean
    assert contents.close_reason == "parent exited without closing the log"
    times = contents.steps.log_time_ns
    assert (times[-1] - times[0]) / 1e9 >= (killed_ns - times[0]) / 1e9 - MAX_LOSS_S
