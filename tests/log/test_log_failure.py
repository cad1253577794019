"""The record survives (issue 28, item 4): a failing log writer is noticed, named and
outlived; two runs never write one file."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from beamrig.errors import OutputExistsError
from beamrig.log.output import check_writable, open_new, refuse_busy
from beamrig.log.reader import recover
from beamrig.log.schema import STEP_NAMES
from beamrig.log.writer import LogWriter

pytestmark = pytest.mark.quiet  # wall-clock timing: runs alone under the default run's -n 2 (tests/conftest.py)

NOTICE_S = 1.0  #: the issue's bound: a failed writer is noticed within a second


def _log_until(log: LogWriter, t_end: float, on_failure=None) -> float | None:
    """Log 1 kHz /step records until ``t_end``; returns when ``log.failure`` appeared."""
    fields = dict.fromkeys(STEP_NAMES, 0)
    k, noticed = 0, None
    while time.monotonic() < t_end:
        fields["cycle"] = k
        log.step(**fields)
        k += 1
        if noticed is None and log.failure is not None:
            noticed = time.monotonic()
        time.sleep(0.001)
    return noticed


@pytest.mark.parametrize("signum, cause", [(signal.SIGKILL, "killed by SIGKILL"),
                                           (signal.SIGTERM, "got SIGTERM")])
def test_a_killed_writer_is_noticed_within_a_second_and_close_does_not_raise(tmp_path, signum, cause):
    path = tmp_path / "run.mcap"
    log = LogWriter(path, {"run": 1})
    _log_until(log, time.monotonic() + 0.5)
    os.kill(log.writer_pid, signum)
    killed = time.monotonic()
    noticed = _log_until(log, killed + 1.5)
    log.close()  # used to raise "log writer … failed: [Errno 32] Broken pipe"
    assert noticed is not None and noticed - killed < NOTICE_S
    assert cause in log.failure
    assert log.dropped > 0  # what came after the failure is counted, not silently lost
    out = recover(path, tmp_path / "rec.mcap")
    assert 0.3 < out.duration_s < 1.0


def test_log_recover_says_what_a_killed_writer_lost(tmp_path):
    path = tmp_path / "run.mcap"
    log = LogWriter(path, {"run": 1})
    _log_until(log, time.monotonic() + 0.4)
    os.kill(log.writer_pid, signal.SIGKILL)
    _log_until(log, time.monotonic() + 0.2)
    log.close()
    run = subprocess.run([sys.executable, "-m", "beamrig", "log", "recover", str(path), "-o",
                          str(tmp_path / "rec.mcap")], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "lost: everything the run logged after" in run.stdout
    info = subprocess.run([sys.executable, "-m", "beamrig", "log", "info", str(tmp_path / "rec.mcap")],
                          capture_output=True, text=True)
    assert "not known: no close record" in info.stdout  # it said "dropped messages 0"


# A loop logging into a file that may not grow beyond a limit: every write past it fails
# (EFBIG), as a full disk fails with ENOSPC, without needing a small file system.
_LIMITED = textwrap.dedent("""
    import resource, signal, sys, time
    from beamrig.log.schema import STEP_NAMES
    from beamrig.log.writer import LogWriter

    if __name__ == "__main__":
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (60_000, 60_000))
        log = LogWriter(sys.argv[1], {"limited": True}, ring_bytes=32 << 10, slot_bytes=8 << 10)
        fields = dict.fromkeys(STEP_NAMES, 0)
        t_failed = None
        for k in range(8000):
            fields["cycle"], fields["t"], fields["w0_m"] = k, k * 1e-3, (k * 7919 % 1000) / 997
            log.step(**fields)
            if t_failed is None and log.failure is not None:
                t_failed = k
            time.sleep(0.0005)
        log.close()
        print(t_failed, log.failure, sep="|")
""")


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_a_write_error_is_named_without_a_traceback_and_the_loop_goes_on(tmp_path):
    path = tmp_path / "run.mcap"
    run = subprocess.run([sys.executable, "-c", _LIMITED, str(path)], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr  # the writer process used to print one
    noticed_at, failure = run.stdout.strip().split("|")
    assert noticed_at != "None" and "File too large" in failure
    assert recover(path, tmp_path / "rec.mcap").steps.data.size > 100


def test_enospc_on_a_small_file_system_is_named(tmp_path):
    mount = tmp_path / "small"
    mount.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=48k", "tmpfs",
                                            str(mount)], capture_output=True).returncode != 0:
        pytest.skip("needs root and mount -t tmpfs (a small file system that fills up)")
    try:
        log = LogWriter(mount / "run.mcap", {"small": True})
        fields = dict.fromkeys(STEP_NAMES, 0)
        t_end = time.monotonic() + 30
        while log.failure is None and time.monotonic() < t_end:
            for k in range(50):
                fields["cycle"], fields["w0_m"] = k, (k * 7919 % 1000) / 997
                log.step(**fields)
            time.sleep(0.005)
        log.close()
        assert log.failure is not None and "No space left on device" in log.failure
    finally:
        subprocess.run(["umount", str(mount)], check=False)


# ---------------------------------------------------------------- one writer per file

def test_force_never_replaces_a_file_another_run_is_writing(tmp_path):
    path = tmp_path / "run.mcap"
    first = LogWriter(path, {"run": 1})
    try:
        with pytest.raises(OutputExistsError, match="being written by another run"):
            refuse_busy(path)
        with pytest.raises(OutputExistsError, match="being written by another run"):
            LogWriter(path, {"run": 2}, overwrite=True, start_timeout_s=20)
    finally:
        first.close()
    refuse_busy(path)  # finished: --force may replace it now
    with open_new(path, overwrite=True) as f:
        f.write(b"new")
    assert path.read_bytes() == b"new"


def test_an_unwritable_output_directory_is_named_before_anything_runs(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(Exception, match="figures directory .* is not writable"):
        check_writable(blocker / "figs", "figures")
    check_writable(tmp_path / "new" / "dir", "log")
    assert not (tmp_path / "new").exists()  # judged by its parent, nothing made
