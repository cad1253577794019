"""A live session from code: the controller on a bus, with its log, and a simulated plant.

:func:`run_controller` is what ``beamrig control`` runs and what ``beamrig demo`` runs
against its plant; it is importable from a notebook or a script::

    from beamrig import config
    from beamrig.rig.session import PlantThread, run_controller

    cfg = config.load("embedded:paper-observer", ["rig.rate_hz=100", "rig.lockstep=true"])
    with PlantThread(cfg, "virtual:nb", mode="lockstep"):
        result = run_controller(cfg, "virtual:nb", duration=1.0)
    print(result.run.fault, result.run.timing.compute_p99_us)

The loop runs on a thread of its own; the caller's thread waits (``watch``: the CLI's
status line), and a :class:`StopRequest` (a signal handler's, or a notebook's
KeyboardInterrupt) stops it safely: zero force, DISABLE.  :class:`PlantThread` and
:class:`PlantProcess` are the demo's simulated plant, as a thread on a virtual bus or
as a ``beamrig plant`` child process.  Nothing here prints: ``announce`` receives the
lines a person should see.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from .summary import ControllerSummary

__all__ = ["PlantProcess", "PlantThread", "SessionSummary", "StopRequest", "run_controller",
           "run_demo_in_process", "run_in_thread"]

Announce = Callable[[str], None]


def _silent(text: str) -> None:
    """The default ``announce``: a session from code says nothing."""


class StopRequest:
    """A stop asked for by a signal, possibly before the node that must stop exists.

    :meth:`attach` each node's ``stop`` once it is built (a request that came earlier
    stops it at once); calling the request stops every attached node.

    While nothing is attached (start-up, JIT, figures), a signal raises
    :class:`KeyboardInterrupt` instead when ``interrupt`` is set: nothing needs a safe
    stop yet, and waiting 15 s for a compile to finish is not honouring Ctrl-C.
    """

    def __init__(self, interrupt: bool = False) -> None:
        self._event = threading.Event()
        self._targets: list[Callable[[], None]] = []
        self.interrupt = interrupt

    def __call__(self) -> None:
        self._event.set()
        if self.interrupt and not self._targets:
            raise KeyboardInterrupt
        for stop in list(self._targets):
            stop()

    def attach(self, stop: Callable[[], None]) -> None:
        self._targets.append(stop)
        if self._event.is_set():
            stop()

    def detach_all(self) -> None:
        self._targets.clear()

    def detach(self, stop: Callable[[], None]) -> None:
        """The node has stopped: a later signal is the command's again (see ``interrupt``)."""
        if stop in self._targets:
            self._targets.remove(stop)

    @property
    def requested(self) -> bool:
        return self._event.is_set()


def run_in_thread(target: Callable[[], Any], name: str) -> tuple[threading.Thread, dict[str, Any]]:
    """Run ``target()`` in a thread; the dict receives ``result`` or ``error``."""
    box: dict[str, Any] = {}

    def body() -> None:
        try:
            box["result"] = target()
        except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
            box["error"] = exc

    thread = threading.Thread(target=body, name=name, daemon=True)
    thread.start()
    return thread, box


Tick = Callable[[], None] | None
Watch = Callable[[threading.Thread, Any, Tick], None]


def _join(thread: threading.Thread, node: Any, tick: Tick = None) -> None:
    """Wait for the loop (calling ``tick`` a few times a second); a KeyboardInterrupt (a
    notebook's stop button) stops it safely."""
    while thread.is_alive():
        try:
            thread.join(0.2)
            if tick is not None:
                tick()
        except KeyboardInterrupt:
            node.stop()


def _operator_tick(log: Any, node: Any, request: "StopRequest", announce: Announce,
                   stopped_by: list[str]) -> Tick:
    """The live view's granted requests: a stop (``/operator/stop``) taken like Ctrl-C,
    ``request()``; a parameter handed to the loop for its next cycle boundary."""
    if log is None:
        return None

    def tick() -> None:
        for note in log.operator_requests():
            kind, _, who = note.partition(" ")
            if kind == "tune":
                name, value, who = who.split(" ", 2)
                node.request_tuning(name, float(value), who)
            elif kind == "stop" and not stopped_by:
                stopped_by.append(who)
                announce(f"control: stop requested from the live view by {who}")
                request()
    return tick


def _close_log(log: Any) -> str | None:
    """Close the run's log; a writer that fails at the end is the run's log failure,
    reported with the summary rather than instead of it."""
    if log is None:
        return None
    try:
        log.close()
    except OSError as exc:
        return str(exc)
    return None


@dataclass(frozen=True)
class SessionSummary:
    """A session's result: the loop's summary and what the session adds around it."""

    run: ControllerSummary
    events: list[str]  #: the recorded events as printout lines
    gains: dict[str, float]  #: c0, c1 and their SI stiffness and damping (:meth:`Scaling.gains_summary`)
    #: the safety limits in model units and SI (:meth:`Scaling.limits_summary`)
    limits: dict[str, float | None] = dataclasses.field(default_factory=dict)
    excitation: str | None = None  #: ``--excite``'s spec
    log: str | None = None  #: the MCAP file
    log_dropped: int | None = None  #: records the writer could not keep up with
    log_failure: str | None = None  #: the log's failure, during the run or at its close
    stopped_by: str | None = None  #: who stopped the run from the live view

    def to_json(self) -> dict[str, Any]:
        """``beamrig control --json``'s object (its keys are contracts; the verdict's
        ``result`` and ``degraded_reasons`` are added by the caller: ``cli/control.judge_run``)."""
        out = self.run.to_json()
        out["events"] = self.events
        if self.stopped_by is not None:
            out["stopped_by"] = self.stopped_by
        out.update(self.gains)
        out.update(self.limits)
        if self.excitation is not None:
            out["excitation"] = self.excitation
        if self.log is not None:
            out["log"] = self.log
            out["log_dropped"] = self.log_dropped
            out["log_failure"] = self.log_failure
        return out


def run_controller(cfg: Any, bus_spec: str, *, rate: float | None = None, duration: float | None = None,
                   log_file: Path | str | None = None, announce: Announce = _silent,
                   bus_options: dict[str, Any] | None = None, overwrite: bool = False,
                   stop: StopRequest | None = None, excite: Any = None, live: Any = None,
                   clear_fault: bool = False,
                   watch: Watch = _join) -> SessionSummary:
    """Open the bus and the log, run the loop until it ends; return its summary.

    ``stop``: a :class:`StopRequest` made before anything slow ran (one that came before
    the loop stops it in its first cycle).  An existing ``log_file`` is refused
    (:class:`~beamrig.errors.OutputExistsError`) unless ``overwrite``.  ``live``: a
    :class:`~beamrig.log.live_view.LiveAddress` the log's writer process also serves the
    run at (needs ``log_file``; its operator's stop request is taken like a signal).
    ``watch(thread, node, tick)`` waits for the loop's thread, calling ``tick`` as it goes
    (the CLI: with a status line).
    """
    from ..config import si_default_warnings
    from ..model.resolution import under_resolved
    from ..protocol.bus import filters_for, open_bus, receive_filters
    from ..protocol.frames import Node
    from ..units import Scaling
    from .controller import ControllerNode, open_controller_log
    from .drive_backend import drive_filters, master_ids

    # a master's own IDs too: a frame on them it did not send is a second master's
    filters = receive_filters(Node.CONTROLLER) + drive_filters(cfg) + filters_for(master_ids(cfg))
    with open_bus(bus_spec, filters=filters, **(bus_options or {})) as bus:
        node = ControllerNode(cfg, bus, rate_hz=rate, duration_s=duration, excitation=excite,
                              clear_fault=clear_fault)
        log = None
        stopped_by: list[str] = []  #: who stopped the run from the live view
        if log_file is not None:
            log = node.log = open_controller_log(log_file, node.cfg, bus_spec, overwrite=overwrite,
                                                 live=live, excitation=node.excitation)
        try:
            for line in [*under_resolved(node.cfg), *si_default_warnings(cfg)]:
                announce(f"warning: {line}")
            gains = None if node.excitation is None else node.excitation.gains
            announce(f"control: {node.rate_hz:g} Hz on {bus_spec}, observer {node.compute.observer_label}, "
                     f"law {node.compute.law_label}, "
                     f"{cfg.nodes} nodes" + (f", logging to {log_file}" if log_file else "")
                     + (f", excitation {excite} (law off; hold {gains.hold_n_per_m:.4g} N/m, "
                        f"{gains.hold_ns_per_m:.4g} N s/m)" if gains is not None else ""))
            announce(f"control: {_limits_line(node.cfg)}")
            request = stop if stop is not None else StopRequest()
            request.attach(node.stop)
            try:
                thread, box = run_in_thread(node.run, "control-loop")
                watch(thread, node, _operator_tick(log, node, request, announce, stopped_by))
            finally:
                request.detach(node.stop)
        finally:
            close_error = _close_log(log)
    if "error" in box:
        raise box["error"]
    run: ControllerSummary = box["result"]
    return SessionSummary(run=run, events=[e.line() for e in node.events],
                          gains=Scaling.gains_summary(node.cfg), limits=Scaling.limits_summary(node.cfg),
                          excitation=None if excite is None else str(excite),
                          log=None if log is None else str(log_file),
                          log_dropped=None if log is None else log.dropped,
                          log_failure=None if log is None else (run.log_failure or log.failure or close_error),
                          stopped_by=stopped_by[0] if stopped_by else None)


def run_demo_in_process(cfg: Any, rate: float, duration: float, log_file: Any, *, mode: str = "lockstep",
                        announce: Announce = _silent, overwrite: bool = False,
                        stop: "StopRequest | None" = None, live: Any = None,
                        watch: "Watch" = _join) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """The controller against a plant thread on a private virtual bus (``demo --in-process``,
    :func:`beamrig.api.run_demo`); the controller's (JSON) and the plant's summaries."""
    import random

    bus = f"virtual:demo-{time.strftime('%Y%m%d-%H%M%S')}-{random.randrange(1 << 30)}"
    with PlantThread(cfg, bus, rate_hz=rate, mode=mode) as plant:
        summary = run_controller(cfg, bus, rate=rate, duration=duration, log_file=log_file,
                                 announce=announce, overwrite=overwrite, stop=stop, live=live,
                                 watch=watch).to_json()
    return summary, plant.summary


def _limits_line(cfg: Any) -> str:
    """The start report's limits and reference, in SI (the REFERENCE event gives W_ref itself)."""
    from ..units import Scaling

    limits, rig = Scaling.limits_summary(cfg), cfg.rig
    speed = limits["speed_limit_m_per_s"]
    where = ("W_ref = the first encoder reading while arming (rig.reference: at_enable)"
             if rig.reference == "at_enable" else "encoder zero (rig.reference: absolute)")
    bound = limits["travel_limit_m"] if rig.reference_limit_m is None else rig.reference_limit_m
    where += f", |W_ref| ≤ {bound:.4g} m" if rig.reference == "at_enable" else ""
    return (f"travel ±{limits['travel_limit_m']:.4g} m about {where}; start window "
            f"{rig.start_window_m * 1e3:g} mm over ≥ {rig.arming_s:g} s of arming; speed limit "
            + ("none" if speed is None else f"{speed:g} m/s")
            + f"; slew {limits['slew_limit_N_per_s']:.4g} N/s; " + _applies(cfg))


def _applies(cfg: Any) -> str:
    """When the drive applies a command: ``drive.apply`` for the native drive, the drive
    kind's own rule otherwise (a CiA 402 drive's RPDO is always synchronous)."""
    from ..drives import drive_kind

    applies = drive_kind(cfg.rig.drive).applies
    return f"drive.apply {cfg.drive.apply}" if applies is None else f"commands applied {applies}"


class PlantThread:
    """The simulated plant as a thread on a virtual bus (``with``: started, then stopped).

    The plant node is the one of ``rig.drive`` (``beamrig/drives.py``: the simulated CiA 402
    drive for ``cia402``).  :attr:`summary` after the block.
    """

    def __init__(self, cfg: Any, bus_spec: str, *, rate_hz: float | None = None, mode: str = "lockstep") -> None:
        self.cfg, self.bus_spec, self.rate_hz, self.mode = cfg, bus_spec, rate_hz, mode
        self.node: Any = None
        self.summary: dict[str, Any] | None = None

    def __enter__(self) -> "PlantThread":
        from ..drives import drive_kind
        from ..protocol.bus import open_bus
        from .plant_node import PlantNode

        kind = drive_kind(self.cfg.rig.drive)
        # the default filters pass beamrig's IDs only: a drive with frames of its own needs every ID
        self._bus = open_bus(self.bus_spec, filters=None) if kind.needs_every_id else open_bus(self.bus_spec)
        try:
            self.node = PlantNode(self.cfg, self._bus, rate_hz=self.rate_hz, mode=self.mode)
        except BaseException:
            self._bus.shutdown()
            raise
        self._thread = threading.Thread(target=self.node.run, name="plant", daemon=True)
        self._thread.start()
        # serving before the controller's first SYNC (its real-time entry takes tens of ms)
        while not self.node.serving.wait(0.02) and self._thread.is_alive():
            pass
        return self

    def __exit__(self, *exc_info: object) -> None:
        if self.node is None:
            return
        node, self.node = self.node, None
        try:
            node.stop()
            self._thread.join(2.0)
            self.summary = node.summary()
        finally:
            self._bus.shutdown()


class PlantProcess:
    """``beamrig plant …`` as a child process (``with``: started, then terminated).

    The child runs in a session of its own (a terminal's Ctrl-C reaches only this
    process, which disables the drive before it stops the plant) and is tied to this
    process's life (it dies with it, even a SIGKILLed one: :mod:`beamrig.rig.lifeline`).
    :meth:`wait_ready` waits for its ready line; :attr:`summary` (its ``--json``
    printout) after the block.
    """

    def __init__(self, command: list[str], *, stop_timeout_s: float = 10.0) -> None:
        self.command = command
        self.stop_timeout_s = stop_timeout_s
        self.proc: subprocess.Popen[str] | None = None
        self.summary: dict[str, Any] | None = None

    @property
    def pid(self) -> int | None:
        return None if self.proc is None else self.proc.pid

    def __enter__(self) -> "PlantProcess":
        from .lifeline import child_environment, die_with_parent

        self.proc = subprocess.Popen(self.command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     start_new_session=True, preexec_fn=die_with_parent,
                                     env=child_environment())
        return self

    def wait_ready(self, stop: StopRequest, timeout_s: float = 120.0) -> bool:
        """Wait for the plant's ready line; False if a stop was requested meanwhile."""
        from ..errors import BeamrigError

        proc = self.proc
        if proc is None or proc.stderr is None:
            raise BeamrigError("the simulated plant was not started (use PlantProcess in a with block)")
        stderr = proc.stderr
        lines: list[str] = []
        ready = threading.Event()

        def reader() -> None:
            for line in stderr:
                lines.append(line.rstrip())
                if line.startswith("plant: ready"):
                    ready.set()

        threading.Thread(target=reader, daemon=True).start()
        t_end = time.monotonic() + timeout_s
        while not ready.wait(0.1):
            if stop.requested:
                return False
            if proc.poll() is not None or time.monotonic() > t_end:
                proc.kill()
                raise BeamrigError("simulated plant did not start: " + (" | ".join(lines[-5:]) or "no output"))
        return True

    def __exit__(self, *exc_info: object) -> None:
        proc = self.proc
        if proc is None or proc.returncode is not None:
            return  # never started, or already collected
        proc.terminate()  # the plant stops on SIGTERM and prints its summary
        try:
            out, _ = proc.communicate(timeout=self.stop_timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
        try:
            self.summary = json.loads(out) if out.strip() else None
        except json.JSONDecodeError:
            self.summary = None
