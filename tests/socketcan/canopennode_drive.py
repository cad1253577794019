"""The CANopenNode CiA 402 test drive (tests/peers/cia402-canopennode/) as a process on the bus.

The drive is built from the independent stack in ``../shared/peers/canopen-stack`` by
``tools/build-canopennode-drive`` (``BEAMRIG_CANOPEN_STACK`` overrides the path).  Where the
stack is absent, or cc/make are, the tests skip with that reason; under ``CI=true`` that is
a failure, as is a stack that does not build anywhere.

Beside the drive: :class:`TipSensor` (the beamrig tip sensor the loop needs each cycle),
``beamrig control --drive cia402`` (:func:`start_control`), and :class:`BusMonitor`, which
records the frames that time the drive's reactions (kernel receive timestamps).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import can
import pytest

from beamrig.cia402 import objects as O

from .rig_processes import STARTUP_TIMEOUT_S, _beamrig, _env, _finished, _Lines

REPO = Path(__file__).resolve().parents[2]
BUILD_SCRIPT = REPO / "tools" / "build-canopennode-drive"
NODE_ID = 16
RT_PRIORITY = 80  #: CANopenLinux ``-p``: its RT thread (CAN receive, SYNC/PDO, the application)
_NO_STACK, _NO_TOOLS = 3, 4  #: tools/build-canopennode-drive's exit codes


def build_drive() -> Path:
    """Build (or find up to date) the drive; skip or fail as the module docstring says."""
    done = subprocess.run([str(BUILD_SCRIPT)], capture_output=True, text=True, timeout=900)
    reason = done.stderr.strip().splitlines()[-1] if done.stderr.strip() else f"exit {done.returncode}"
    if done.returncode in (_NO_STACK, _NO_TOOLS):
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true but the CANopenNode test drive cannot be built: {reason}", pytrace=False)
        pytest.skip(reason)
    if done.returncode != 0:
        pytest.fail(f"the CANopenNode test drive does not build:\n{done.stderr[-4000:]}", pytrace=False)
    return Path(done.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------- the drive's event log

_FIELD = re.compile(r"(\w+)=(\S+)")


@dataclass(frozen=True)
class DriveEvent:
    """One line of the drive's event log (drive_app.c): CLOCK_MONOTONIC time, kind, fields."""

    t: float
    kind: str
    text: str
    fields: dict[str, str] = field(default_factory=dict)

    @property
    def transition(self) -> tuple[str, str] | None:
        """(from, to) of a STATE line."""
        match = re.match(r"(\w+) -> (\w+)", self.text)
        return (match.group(1), match.group(2)) if self.kind == "STATE" and match else None

    def ms(self, key: str) -> float:
        return float(self.fields[key])


def read_events(path: Path) -> list[DriveEvent]:
    events = []
    if not path.exists():
        return events
    for line in path.read_text().splitlines():
        parts = line.split(" ", 2)
        if len(parts) < 2:
            continue
        text = parts[2] if len(parts) > 2 else ""
        events.append(DriveEvent(float(parts[0]), parts[1], text, dict(_FIELD.findall(text))))
    return events


class Drive:
    """The test drive on ``iface`` as node :data:`NODE_ID`, its event log in ``log``."""

    def __init__(self, binary: Path, iface: str, log: Path, options: tuple[str, ...] = ()) -> None:
        self.log = log
        # root (the guest, a bench PC): the stack's RT thread at SCHED_FIFO, as a drive's firmware
        priority = ("-p", str(RT_PRIORITY)) if os.geteuid() == 0 else ()
        self.process = subprocess.Popen([str(binary), "--log", str(log), *options, iface, "-i", str(NODE_ID),
                                         *priority],
                                        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                        stderr=subprocess.PIPE, text=True)
        self._stderr = _Lines(self.process.stderr)

    def wait_running(self, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any("running" in line for line in self._stderr.lines):
                return
            if self.process.poll() is not None:
                break
            time.sleep(0.05)
        raise AssertionError(f"the CANopenNode drive did not start: {self.stderr()}")

    def events(self) -> list[DriveEvent]:
        return read_events(self.log)

    def wait_for(self, predicate, timeout: float) -> DriveEvent | None:
        """The first event ``predicate`` accepts, waiting up to ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while True:
            hit = next((e for e in self.events() if predicate(e)), None)
            if hit is not None or time.monotonic() > deadline:
                return hit
            time.sleep(0.05)

    def entered(self, state: str):
        return lambda e: e.transition is not None and e.transition[1] == state

    def inject_over_temperature(self) -> None:
        """SIGUSR1: the drive faults with EMCY 0x4310 (drive_app.c)."""
        self.process.send_signal(signal.SIGUSR1)

    def silence_heartbeat(self) -> None:
        """SIGUSR2: the drive's heartbeat producer stops, its PDOs go on."""
        self.process.send_signal(signal.SIGUSR2)

    def stderr(self) -> str:
        return "".join(self._stderr.lines)[-3000:]

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()

    def __enter__(self) -> "Drive":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


class TipSensor:
    """``python -m tests.socketcan.tip_sensor_peer IFACE`` until :meth:`stop`."""

    def __init__(self, iface: str) -> None:
        from .tip_sensor_peer import READY_LINE

        self.process = subprocess.Popen([sys.executable, "-m", "tests.socketcan.tip_sensor_peer", iface],
                                        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                        stderr=subprocess.PIPE, text=True, env=_env(), cwd=REPO)
        self._stderr = _Lines(self.process.stderr)
        if not self._stderr.wait_for(READY_LINE, STARTUP_TIMEOUT_S):
            self.stop()
            raise AssertionError(f"the tip sensor did not start: {''.join(self._stderr.lines)[-2000:]}")

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()

    def __enter__(self) -> "TipSensor":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


# ---------------------------------------------------------------------- the controller


class Control:
    """``beamrig control --drive cia402 --lockstep --json [--log LOG]`` on ``iface``."""

    def __init__(self, iface: str, rate_hz: float, duration_s: float, log: Path | None, *extra: str) -> None:
        logging = ("--log", str(log)) if log is not None else ()
        self.process = subprocess.Popen(
            _beamrig("control", "--bus", iface, "--rate", f"{rate_hz:g}", "--duration", f"{duration_s:g}",
                     *logging, "--json", "--lockstep", "--drive", "cia402", *extra),
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
        self._stdout, self._stderr = _Lines(self.process.stdout), _Lines(self.process.stderr)

    def wait(self, timeout: float):
        try:
            self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
            self._stderr.lines.append(f"\n(killed after {timeout:g} s)")
        return _finished(self.process, self._stdout.text(), self._stderr.text())

    def stderr(self) -> str:
        return "".join(self._stderr.lines)[-4000:]

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()

    def __enter__(self) -> "Control":
        return self

    def __exit__(self, *exc) -> None:
        self.kill()


# ---------------------------------------------------------------------- the bus


class BusMonitor:
    """Records the frames of ``ids`` with their kernel receive timestamps, on a thread."""

    def __init__(self, iface: str, ids) -> None:
        self.frames: list[tuple[float, int, bytes]] = []
        self._bus = can.Bus(interface="socketcan", channel=iface,
                            can_filters=[{"can_id": i, "can_mask": 0x7FF} for i in ids])
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._pump, daemon=True)
        self._thread.start()

    def _pump(self) -> None:
        while not self._stop.is_set():
            msg = self._bus.recv(0.1)
            if msg is not None and not msg.is_error_frame:
                self.frames.append((msg.timestamp, msg.arbitration_id, bytes(msg.data)))

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5)
        self._bus.shutdown()

    def last(self, can_id: int, before: float = float("inf")) -> float | None:
        times = [t for t, i, _ in self.frames if i == can_id and t < before]
        return max(times) if times else None

    def first(self, can_id: int, data_prefix: bytes = b"", after: float = 0.0) -> float | None:
        times = [t for t, i, d in self.frames if i == can_id and d.startswith(data_prefix) and t > after]
        return min(times) if times else None

    def __enter__(self) -> "BusMonitor":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def emcy_prefix(code: int) -> bytes:
    return code.to_bytes(2, "little")


def sdo_transcript(frames, node_id: int = NODE_ID) -> list[str]:
    """The master's expedited SDO requests and the drive's answers, one line per object:
    ``0x6076:00 write accepted`` / ``0x6060:00 write refused 0x06090030``."""
    lines, pending = [], None
    for _, can_id, data in frames:
        if can_id == O.SDO_RX_BASE + node_id and len(data) == 8:
            command = data[0] >> 5
            what = {1: "write", 2: "read"}.get(command)
            if what is not None:
                pending = (what, int.from_bytes(data[1:3], "little"), data[3])
        elif can_id == O.SDO_TX_BASE + node_id and len(data) == 8 and pending is not None:
            what, index, sub = pending
            if data[0] == 0x80:
                answer = f"refused 0x{int.from_bytes(data[4:8], 'little'):08X}"
            else:
                answer = "accepted" if what == "write" else f"= 0x{int.from_bytes(data[4:8], 'little'):X}"
            lines.append(f"0x{index:04X}:{sub:02X} {what} {answer}")
            pending = None
    return lines


SDO_IDS = (O.SDO_RX_BASE + NODE_ID, O.SDO_TX_BASE + NODE_ID)
