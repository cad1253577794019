"""``beamrig plant`` and ``beamrig control`` as separate processes on one SocketCAN bus.

Start-up budget: under QEMU/TCG (tools/vcan-vm) each process spends ≈ 10-20 s
importing numba and loading its compiled kernels before it serves the bus, so
the waits here are generous; nothing asserts timing.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import can

from beamrig.protocol import frames as F
from beamrig.protocol.bus import filters_for, open_bus
from beamrig.protocol.codec import Decoder

STARTUP_TIMEOUT_S = 180.0  #: process start-up (imports, JIT cache loads) under TCG
READY_LINE = "plant: ready on "
LOOP_LINE = "control: "  #: printed when the controller's loop is about to start


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONUNBUFFERED="1")


def _beamrig(*args: str) -> list[str]:
    return [sys.executable, "-m", "beamrig", *args]


@dataclass
class Finished:
    """A finished process: exit code, the ``--json`` summary (None if none) and stderr."""

    returncode: int
    summary: dict | None
    stderr: str

    def describe(self) -> str:
        summary = self.summary or {}
        brief = {key: summary[key] for key in ("fault", "fault_message", "result", "degraded_reasons",
                                               "events", "cycles",
                                               "missed_cycles", "frames_lost", "frames_bad",
                                               "drive_state", "drive_fault") if key in summary}
        return f"exit {self.returncode} {brief}\n--- stderr ---\n{self.stderr[-4000:]}"


def _finished(process: subprocess.Popen, stdout: str, stderr: str) -> Finished:
    try:
        summary = json.loads(stdout) if stdout.strip() else None
    except json.JSONDecodeError:
        summary = None
    return Finished(process.returncode, summary, stderr)


class _Lines:
    """Collects a process's output stream on a thread; lets the caller wait for a line."""

    def __init__(self, stream) -> None:
        self.lines: list[str] = []
        self._changed = threading.Condition()
        self._thread = threading.Thread(target=self._pump, args=(stream,), daemon=True)
        self._thread.start()

    def _pump(self, stream) -> None:
        for line in stream:
            with self._changed:
                self.lines.append(line)
                self._changed.notify_all()
        with self._changed:
            self.lines.append("")  # end of stream
            self._changed.notify_all()

    def wait_for(self, prefix: str, timeout: float) -> bool:
        with self._changed:
            return self._changed.wait_for(
                lambda: any(line.startswith(prefix) for line in self.lines) or "" in self.lines,
                timeout) and any(line.startswith(prefix) for line in self.lines)

    def text(self) -> str:
        self._thread.join(timeout=10)
        return "".join(self.lines)


class PlantProcess:
    """``beamrig plant --mode lockstep`` serving ``iface`` until :meth:`stop`."""

    def __init__(self, iface: str, rate_hz: float, extra: tuple[str, ...] = ()) -> None:
        self.process = subprocess.Popen(
            _beamrig("plant", "--bus", iface, "--mode", "lockstep", "--rate", f"{rate_hz:g}",
                     "--json", *extra),
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            env=_env())
        self._stderr = _Lines(self.process.stderr)
        self.result: Finished | None = None

    def wait_ready(self, timeout: float = STARTUP_TIMEOUT_S) -> None:
        if not self._stderr.wait_for(READY_LINE, timeout):
            self.stop()
            raise AssertionError(f"the plant did not become ready in {timeout:g} s: "
                                 f"{self.result.describe()}")

    def pause(self) -> None:
        """SIGSTOP: the plant sends nothing (no heartbeats) until :meth:`resume`."""
        self.process.send_signal(signal.SIGSTOP)

    def resume(self) -> None:
        self.process.send_signal(signal.SIGCONT)

    def stop(self, timeout: float = 60.0) -> Finished:
        """SIGTERM (a clean stop: the plant prints its summary), then the result."""
        if self.result is None:
            if self.process.poll() is None:
                self.process.send_signal(signal.SIGTERM)
                self.resume()  # a paused plant must run to handle SIGTERM
            try:
                stdout = self.process.stdout.read()
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
            self.process.stdout.close()
            self.result = _finished(self.process, stdout, self._stderr.text())
        return self.result

    def __enter__(self) -> "PlantProcess":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def assert_no_fault_but_timing(finished: "Finished") -> dict:
    """The run ended without a fault, and its verdict is ``ok`` or degraded by timing alone.

    The guest runs under TCG: ``beamrig control`` takes ≈ 50 ms a cycle at 50 Hz there, so
    it misses and overruns cycles (a lockstep run loses no frame for it: what these tests
    check).  The verdict says so (``degraded``, exit 1, rig/verdict.py); any other reason —
    a fault, a failed log, a plant whose energy grew — is a failure here."""
    summary = finished.summary
    assert summary is not None, finished.describe()
    assert summary["fault"] is None, finished.describe()
    others = [r for r in summary.get("degraded_reasons", [])
              if not (r.startswith("missed ") or " cycles overran " in r)]
    assert not others, finished.describe()
    assert finished.returncode == (0 if summary.get("result") == "ok" else 1), finished.describe()
    return summary


class ControlProcess:
    """``beamrig control --lockstep --json --log LOG`` on ``iface`` for ``duration_s`` after
    enabling (lockstep: it waits for each cycle's replies, so a stall of the guest or the
    host loses no frame; the plant's drive counts SYNC cycles: ``rig/sync_clock.py``)."""

    def __init__(self, iface: str, rate_hz: float, duration_s: float, log: Path) -> None:
        self.log = log
        self.process = subprocess.Popen(
            _beamrig("control", "--bus", iface, "--rate", f"{rate_hz:g}",
                     "--duration", f"{duration_s:g}", "--log", str(log), "--json", "--lockstep",
                     "--set", "rig.max_missed_fraction=0.5"),  # a guest's stalls: not a timing test
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            env=_env())
        self._stdout = _Lines(self.process.stdout)
        self._stderr = _Lines(self.process.stderr)

    def wait_loop_starting(self, timeout: float = STARTUP_TIMEOUT_S) -> None:
        """Until the controller announces its loop (warm-up done, bus and log open)."""
        if not self._stderr.wait_for(LOOP_LINE, timeout):
            raise AssertionError(f"the controller did not start its loop in {timeout:g} s:\n"
                                 f"{''.join(self._stderr.lines)[-4000:]}")

    def wait(self, timeout: float) -> Finished:
        try:
            self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
            self._stderr.lines.append(f"\n(killed after {timeout:g} s)")
        return _finished(self.process, self._stdout.text(), self._stderr.text())


@contextlib.contextmanager
def started_rig(iface: str, rate_hz: float, duration_s: float, log: Path):
    """Start the plant, then the controller; yield both once the controller's loop starts.

    The plant is paused (SIGSTOP) from "ready" until the controller announces its
    loop.  Otherwise the kernel queues the plant's heartbeats (10 Hz each node) on
    the controller's socket, opened before its warm-up (≈ 20-30 s under TCG), and
    the controller, which takes the oldest queued samples each cycle and stops
    reading once it has one of each, runs as many cycles behind as it took to
    drain that backlog, for the whole run: a rig defect this start-up sidesteps so
    the other checks can see the bus itself.
    """
    with PlantProcess(iface, rate_hz) as plant:
        plant.wait_ready()
        plant.pause()
        control = ControlProcess(iface, rate_hz, duration_s, log)
        try:
            control.wait_loop_starting()
        finally:
            plant.resume()
        try:
            yield plant, control
        finally:
            if control.process.poll() is None:
                control.process.kill()
                control.process.wait()


def wait_until_enabled(iface: str, timeout: float = STARTUP_TIMEOUT_S) -> int:
    """Watch DRIVE_STATUS on ``iface`` until the drive reports ENABLED; return frames seen."""
    decoder = Decoder()
    seen = 0
    deadline = time.monotonic() + timeout
    with open_bus(iface, filters=filters_for([F.DRIVE_STATUS.can_id])) as bus:
        while time.monotonic() < deadline:
            msg = bus.recv(timeout=1.0)
            if msg is None or msg.is_error_frame:
                continue
            seen += 1
            _, values, _ = decoder.decode(msg.arbitration_id, msg.data)
            if values is not None and values[0] == F.DriveState.ENABLED:
                return seen
    raise AssertionError(f"the drive was not ENABLED within {timeout:g} s ({seen} DRIVE_STATUS frames)")


def raw_bus(iface: str) -> can.BusABC:
    """A python-can SocketCAN bus with no filters: sees (and may send) everything."""
    return open_bus(iface, filters=None)
