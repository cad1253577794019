"""The controller node: one fixed-rate loop, SYNC → measurements → observer → force command.

:meth:`ControllerNode._cycle_once` is the cycle as a script (period T, deadlines from
``firmware-protocol/PROTOCOL.md`` §5; the whole cycle is described once, in
``docs/architecture.md``, "The control cycle"), calling one part per job:

* :class:`~beamrig.rig.intake.Intake`: drain, collect, decode and take the replies,
  count frames and repeated ones (:mod:`.intake`);
* :class:`~beamrig.rig.control_step.ControlStep`: observer + passivity law, one numba call;
* :func:`~beamrig.rig.supervisor.supervise`: the safety rules, a pure function of the
  cycle's :class:`~beamrig.rig.supervisor.CycleState` (a fault zeroes this very
  cycle's command and moves the loop to STOPPING);
* :class:`~beamrig.rig.sequencer.PhaseSequencer`: ARMING → RUNNING → STOPPING → DONE,
  the drive's enable and disable handshakes;
* :class:`~beamrig.rig.recorder.CycleRecorder`: timing statistics, status line, ``/step``.

Any exception inside the loop is caught by :meth:`ControllerNode.run`: zero force,
DISABLE, an ``INTERNAL`` fault naming the exception.  Nothing on the loop thread
allocates beyond small temporaries, compiles, prints or touches disk: the kernel is
solved (or loaded) and the observer JIT-compiled in the constructor, codecs are built
there, and logging goes through :class:`beamrig.log.writer.LogWriter`'s non-blocking
hand-off.
"""

from __future__ import annotations

import collections
import math
import threading
import time
from typing import Any

import can

from ..config import Config, resolved
from ..errors import ConfigError, ProtocolError, RealtimeRefusedError, StartupStopped
from ..protocol import frames as F
from ..protocol.codec import Encoder
from .control_step import ControlStep
from .cycle_stats import CycleStats
from .drive_backend import make_drive
from .events import Event, EventName, event_name
from .excitation import Excitation
from .intake import BASE, DUPLICATE_WARN_CYCLES, Counters, Intake
from .loop_config import rig_config
from .masters import OwnFrames
from .node import BusNode
from .phase import Phase
from .recorder import CycleRecorder, LiveStatus
from .scheduler import PeriodicTimer, RealtimeRequest, RealtimeScope
from .summary import ControllerSummary
from .stall_recorder import StallRecorder
from .sequencer import ENABLE_MIN_CYCLES, ENABLE_TIMEOUT_S, STOP_CYCLES, PhaseSequencer
from .stage import StageReference
from .supervisor import CycleState, Limits, Supervisor
from .tuning import TUNABLE, tuned_message

__all__ = ["ControllerNode", "Counters", "Event", "LiveStatus", "open_controller_log",
           "ENABLE_TIMEOUT_S", "ENABLE_MIN_CYCLES", "STOP_CYCLES", "DUPLICATE_WARN_CYCLES",
           "DUPLICATE_NODE_CYCLES"]

DUPLICATE_NODE_CYCLES = 10  #: cycles in a row with repeated cycle frames: DUPLICATE_NODE
ESTOP_REPEAT_S = 0.01  #: an asserted ESTOP is resent this often while the loop stops (PROTOCOL.md §4)
_SAFE_STOP_ROUNDS = 3  #: zero-force + DISABLE rounds sent after an internal error
_FAULT, _ENABLED = F.DriveState.FAULT, F.DriveState.ENABLED
_ARMING, _RUNNING, _STOPPING, _DONE = Phase.ARMING, Phase.RUNNING, Phase.STOPPING, Phase.DONE


class ControllerNode(BusNode):
    """The live loop on ``bus``; :meth:`run` blocks until the run ends.

    Parameters
    ----------
    cfg : Config
        Run config; the loop runs at ``rate_hz`` (default ``rig.rate_hz``) and the
        observer's Δt is one period in model units.
    bus : can.BusABC
    duration_s : float, optional
        Run this long after the drive is enabled (None: until :meth:`stop`).
    log : LogWriter, optional
        Receives every frame, one ``/step`` record and the ŵ shape per cycle, events.
    """

    def __init__(self, cfg: Config, bus: can.BusABC, *, rate_hz: float | None = None,
                 duration_s: float | None = None, log: Any = None, kernel_cache_dir: Any = None,
                 excitation: Any = None, clear_fault: bool = False) -> None:
        self.cfg = cfg = rig_config(cfg, rate_hz)
        self.scale = cfg.scaling  # the run's, computed once with its config: every part takes it
        rt = cfg.rig
        self.duration_s = duration_s
        self.rate_hz = rt.rate_hz
        self.period_ns = round(1e9 / self.rate_hz)
        self.period_us = round(self.period_ns / 1000)
        if not 1 <= self.period_us <= 0xFFFF:
            raise ConfigError(f"rig.rate_hz: {self.rate_hz} gives a period outside 1..65535 µs")
        period_s = 1.0 / self.rate_hz
        self._log = None  # events during construction go nowhere (set below)
        super().__init__(bus, period_s)
        # V̂ is for people (status line, log), not for the law: ~100 Hz is plenty
        self.compute = ControlStep(cfg, kernel_cache_dir=kernel_cache_dir,
                                   energy_every=max(1, round(self.rate_hz / 100)),
                                   deferred_energy=True)  # refreshed after the command is sent
        self.encoder = Encoder(F.Node.CONTROLLER)
        self.drive = make_drive(self, clear_fault)  # native frames or CiA 402 (rig/drive_backend.py)
        self._cycle = 0  #: the SYNC cycle in progress
        self.timer = PeriodicTimer(self.period_ns, round(rt.spin_us * 1000))
        # cycle-counted timeouts never drop below the protocol's floor (PROTOCOL.md §7)
        travel_limit_m = self.scale.length_to_si(resolved(rt.travel_limit, "rig.travel_limit"))
        reference_limit_m = (math.inf if rt.reference != "at_enable" else
                             travel_limit_m if rt.reference_limit_m is None else rt.reference_limit_m)
        self.state = CycleState(Limits(
            sensor_timeout=F.timeout_cycles(rt.sensor_timeout_cycles, period_s),
            status_timeout=F.timeout_cycles(F.STATUS_TIMEOUT_CYCLES, period_s),
            travel_limit_m=travel_limit_m,
            duplicate_node_cycles=DUPLICATE_NODE_CYCLES,
            speed_limit_mps=math.inf if rt.speed_limit_m_per_s is None else rt.speed_limit_m_per_s,
            start_window_m=rt.start_window_m, reference=rt.reference, reference_limit_m=reference_limit_m))
        self.stage = StageReference(rt.reference, self.rate_hz)  # W_ref and the base speed
        self.supervisor = Supervisor()  # rig/supervisor.py's RULES
        # one master per bus (rig/masters.py): the master frames this node sends, and foreign ones
        self._own = OwnFrames({F.SYNC.can_id} | self.drive.master_ids, echoes=_echoes(bus))
        self.intake = Intake(self, self._receive, self.state, self.drive, self._own,
                             collect_ns=round(rt.collect_window * self.period_ns),
                             lockstep=rt.lockstep, busy_poll=rt.busy_poll)
        self.counters = self.intake.counters
        self.sequencer = PhaseSequencer(self.drive, self.event, rate_hz=self.rate_hz,
                                        duration_s=duration_s, estop=self._assert_estop,
                                        arming_s=rt.arming_s)
        self.estop_sent = 0  #: ESTOP frames this controller sent (PROTOCOL.md §8: faults disabling cannot end)
        self._estop_asserted = False
        self._estop_every = max(1, round(ESTOP_REPEAT_S * self.rate_hz))
        cycles = ((duration_s or 600.0) * self.rate_hz + self.sequencer.enable_timeout_cycles
                  + self.sequencer.stop_cycles)
        self.stats = CycleStats(int(min(cycles, 10 * 60 * self.rate_hz)))
        self.status = LiveStatus()
        self.recorder = CycleRecorder(self.compute, self.state, self.counters, self.status,
                                      self.stats, self.scale, self.period_ns, self.event)
        self.log = log
        self.fault: Event | None = None
        self._stop = threading.Event()
        self.realtime_report: list[str] = []
        # entered when the loop starts, left when run() returns, however it ends
        self._realtime = RealtimeScope(RealtimeRequest(priority=rt.realtime_priority, cpu=rt.cpu,
                                                       lock_memory=rt.lock_memory),
                                       latency_us=rt.cpu_dma_latency_us)
        self._command_deadline_ns = round(F.COMMAND_DEADLINE * self.period_ns)
        self.late_commands = 0  #: FORCE_COMMANDs queued after COMMAND_DEADLINE·T
        self._heartbeat_every = max(1, round(F.HEARTBEAT_PERIOD_S * self.rate_hz))
        #: ``--excite`` (an ExcitationSpec): rig/excitation.py's command replaces the law's
        self.excitation = None if excitation is None else Excitation(cfg, excitation)
        #: live tuning (``--allow-tuning``): (gain, value, client) queued by the command's
        #: main thread, applied by the loop at its next cycle boundary (deque: no lock)
        self._tuning_requests: collections.deque[tuple[str, float, str]] = collections.deque()
        self.tuned: list[dict[str, Any]] = []  #: the changes applied: key, old, new, cycle, client
        #: ``rig.stall_record_ms``: the loop thread's late cycles and what held it (diagnostics)
        self.stall_recorder = StallRecorder("controller", rt.stall_record_ms, expected_ms=1e3 / self.rate_hz)

    @property
    def log(self) -> Any:
        """The run's LogWriter (or None): frames, ``/step`` records, events."""
        return self._log

    @log.setter
    def log(self, log: Any) -> None:
        self._log = self.intake.log = self.recorder.log = log

    @property
    def run_start_cycle(self) -> int:
        """The cycle the drive reported ENABLED (0 before)."""
        return self.sequencer.run_start_cycle

    @property
    def log_failure(self) -> str | None:
        """Why the log stopped during the run (LOG_FAILED), else None."""
        return self.recorder.log_failure

    @property
    def lockstep_waits(self) -> int:
        """Lockstep: cycles whose replies came after the collect window."""
        return self.intake.lockstep_waits

    # ------------------------------------------------------------------ events

    def _log_event(self, level: str, name: str | EventName, message: str) -> None:
        if self._log is not None:
            self._log.event(level, event_name(name), message)

    def _fail(self, code: F.FaultCode, message: str) -> None:
        if self.fault is None:
            self.fault = (self.event("error", code.name, message)
                          or Event(time.monotonic_ns() - self._t0_ns, "error", code.name, message))
        if self.status.phase < _STOPPING:
            self.status.phase = _STOPPING

    def stop(self) -> None:
        """Request a safe stop (zero force, disable); safe to call from any thread."""
        self._stop.set()

    @property
    def stop_requested(self) -> bool:
        """:meth:`stop` was called (a drive's start-up polls it while it waits: homing)."""
        return self._stop.is_set()

    def request_tuning(self, key: str, value: float, client: str = "") -> None:
        """Set a tunable parameter (``rig/tuning.py``: the gains, c̃0, the chirp's amplitude)
        at the next cycle boundary (any thread; the bounds were checked by the live view:
        ``rig.tuning``)."""
        if key not in TUNABLE:
            raise ConfigError(f"{key}: not tunable live (tunable: {', '.join(TUNABLE)})")
        self._tuning_requests.append((key, value, client))

    def _apply_tuning(self, cycle: int) -> None:
        """Between two numba steps: the queued gains, each a ``TUNED`` log event that
        replay applies at the same cycle (the event log's rate limit is bypassed)."""
        while self._tuning_requests:
            key, value, client = self._tuning_requests.popleft()
            tunable = TUNABLE[key]
            old = tunable.get(self)
            try:
                tunable.set(self, value)
            except ConfigError as exc:  # e.g. c̃0 of the modal observer (observer.kind: auto)
                self.event("warning", EventName.TUNE_REFUSED, f"{key} = {value!r} at cycle {cycle}: {exc}")
                continue
            self.tuned.append({"key": key, "old": old, "new": value, "cycle": cycle, "client": client})
            self._log_event("info", EventName.TUNED, tuned_message(key, old, value, cycle, client))

    def _sent(self, msg: can.Message) -> None:
        self._own.sent(msg.arbitration_id, msg.data)
        if self._log is not None:
            self._log.frame("tx", msg)

    # ------------------------------------------------------------------ the loop

    def run(self) -> ControllerSummary:
        """Run until the duration ends, :meth:`stop` is called or a fault; return the summary.

        Never raises for what happens inside the loop: an exception is an ``INTERNAL``
        fault, and the drive is sent zero force and DISABLE before this returns.
        """
        try:
            self._start()
            while self.status.phase is not _DONE and self._cycle_once():
                pass
        except RealtimeRefusedError:
            raise  # rig.require_realtime: no cycle ran, nothing to make safe; the CLI says why
        except Exception as exc:  # noqa: BLE001 - the guard of the loop thread
            self._internal_error(exc)
        finally:
            self._realtime.exit()  # the caller's scheduling, affinity, memory lock, heap as before
            self.stall_recorder.close()
        self.drive.finish()
        if self._log is not None:  # the log's head went out before W_ref was known: at its close
            self._log.close_metadata["beamrig.reference"] = {
                "reference": self.stage.mode, "reference_m": repr(self.stage.reference_m),
                "arming_samples": str(self.stage.samples)}
        try:
            self.eventlog.flush()
        except Exception:  # noqa: BLE001 - a failed log: the tallies are in memory all the same
            pass
        return self.summary()

    def _start(self) -> None:
        if self.cfg.rig.require_realtime:
            self._realtime.check_granted()  # before the drive is touched
        try:
            lines = self.drive.start()  # before the heap freeze: SDO configuration may block
        except StartupStopped as exc:  # Ctrl-C while the drive homed: the drive was left disabled
            self.event("info", EventName.STOP, f"stop requested during the drive's start-up: {exc}")
            self.status.phase = _DONE
            return
        except (ProtocolError, ConfigError) as exc:  # the drive did not take its configuration: no cycle runs
            self._fail(F.FaultCode.DRIVE_FAULT, f"drive start-up failed: {exc}")
            self.status.phase = _DONE
            return
        if lines:
            self.event("info", EventName.DRIVE, "; ".join(lines))
        self.realtime_report = self._realtime.enter()  # heap frozen, then the thread's settings
        if self.cfg.rig.require_realtime and self._realtime.refused:
            # granted on the probe, refused now (the drive's start-up ran between: a grown heap
            # mlockall cannot lock, a CPU gone offline): still no cycle without real time
            self._realtime.exit()
            self.drive.finish()
            raise RealtimeRefusedError([(o.name, o.reason) for o in self._realtime.refused])
        self._t0_ns = self.recorder.t0_ns = self.timer.start()
        self.stall_recorder.start()
        # one event: the event log keeps only the first of a name within a second
        self.event("info", EventName.REALTIME, "; ".join(self.realtime_report))

    def _cycle_once(self) -> bool:
        """One cycle; False once the run is DONE."""
        deadline, late_ns = self.timer.wait()
        self.stall_recorder.tick()
        cycle = self._cycle + 1
        if self._tuning_requests:  # live tuning: between two numba steps, never inside one
            self._apply_tuning(cycle)
        intake, compute, state = self.intake, self.compute, self.state
        intake.drain()  # before SYNC: whatever is queued answers an earlier one
        self._cycle = intake.cycle = cycle
        self._send_sync(cycle)
        got, last_rx = intake.collect(deadline)
        intake.close_cycle(got)  # the cycle's tally: missing samples, lost and repeated frames
        t_compute = time.monotonic_ns()
        if got & BASE:
            self._stage_sample(cycle)
        was_running = self.status.phase is _RUNNING
        excite = self.excitation
        base = state.base_m - state.reference_m  # the law and the observer act on W − W_ref
        compute.fused(state.w0_m, state.phi0_rad, base, state.wt0_mps, was_running and excite is None)
        if excite is not None and was_running:  # an identification run: the law is off
            compute.override(excite(cycle - self.sequencer.run_start_cycle - 1, base))
        self._supervise()
        phase = self.status.phase
        if was_running and phase is not _RUNNING:  # a fault raised above zeroes this very command
            compute.law.reset()
            compute.override(0.0)
        t_computed = time.monotonic_ns()
        self.drive.command(compute.u_n, cycle)
        t_sent = time.monotonic_ns()
        compute.update_energy()  # V̂ is for people, not for the law: after the command
        if t_sent - deadline > self._command_deadline_ns:
            self.late_commands += 1
        self._advance(phase, cycle)
        self.recorder.record(cycle, deadline, late_ns, got, last_rx, phase, t_compute, t_computed, t_sent)
        return self.status.phase is not _DONE

    def _stage_sample(self, cycle: int) -> None:
        """A fresh encoder sample: the base speed, and while arming the reference and the span."""
        state, stage = self.state, self.stage
        if self.status.phase is _ARMING:
            stage.arming_sample(state.base_m)
            state.reference_m, state.arming_span_m = stage.reference_m, stage.span_m
            state.arming_samples = stage.samples
        # the encoder's own W_t (BASE_ENCODER, 0x606C): a backward difference only without it
        state.base_speed_mps = stage.speed(cycle, state.base_m, state.base_mps)

    def _send_sync(self, cycle: int) -> None:
        """The drive's own SYNC (CiA 402: first, so the plant steps before the tip samples),
        beamrig's SYNC, and the heartbeat every HEARTBEAT_PERIOD_S."""
        drive = self.drive
        drive.sync(cycle)
        if drive.state is _FAULT:  # the backend's own verdict (CiA 402: heartbeat lost)
            self.state.drive_state, self.state.drive_fault = _FAULT, drive.fault
        self._send(F.SYNC.can_id, self.encoder.encode_sync(cycle, self.period_us))
        if cycle % self._heartbeat_every == 1:
            drive.heartbeat()  # native: beamrig's 3 bytes; CiA 402: CiA 301's 1 byte

    def _supervise(self) -> None:
        """The safety rules on the cycle's state (a fault → STOPPING), then a stop request."""
        state = self.state
        state.phase = self.status.phase
        state.non_finite = not self.compute.finite
        state.bus_failure = self.bus_failure(state.timed_out) if self._rx_failures else None
        # RUNNING cycles in a row whose newest drive status is not ENABLED (the DRIVE_DISABLED
        # rule): a status one cycle late still says so; no status at all is the status timeout
        state.disabled_cycles = (state.disabled_cycles + 1 if state.phase is _RUNNING
                                 and state.drive_state is not _ENABLED else 0)
        if state.drive_state is _FAULT:
            state.drive_fault_detail = self.drive.fault_detail()
        fault = self.supervisor(state)
        if fault is not None:
            message = fault.message
            if state.bus_failure and self.fault is None:  # DISABLE may never reach the drive
                message = f"{message}; {self._assert_estop(fault.code)}"
            self._fail(fault.code, message)
        elif state.phase <= _RUNNING and self._stop.is_set():
            self.event("info", EventName.STOP, "stop requested")
            self.status.phase = _STOPPING

    def _advance(self, phase: Phase, cycle: int) -> None:
        """The phase sequencer's step after the command (a fault it reports stops the run)."""
        if self._estop_asserted and cycle % self._estop_every == 0:
            self._send_estop()  # asserted: resent while the loop stops
        following, fault = self.sequencer.advance(phase, cycle, self.state)
        if fault is not None:
            self._fail(fault.code, fault.message)
        else:
            self.status.phase = following
        if phase is _ARMING and self.status.phase is not _ARMING and not self.stage.fixed:
            self.stage.fix()  # W_ref stays as it is, whether the drive was enabled or not
            if self.status.phase is _RUNNING:
                self.event("info", EventName.REFERENCE, self.stage.describe())

    def _send_estop(self, reason: F.FaultCode | None = None) -> bool:
        """One ESTOP frame naming the run's fault, or ``reason`` before it is recorded (never
        raises: the bus may be what failed)."""
        if reason is None:
            reason = F.FaultCode.__members__.get(self.fault.name if self.fault else "", F.FaultCode.DRIVE_FAULT)
        try:
            sent = self.drive.estop(reason)
        except Exception:  # noqa: BLE001 - a broken backend or bus: the drive's watchdog remains
            sent = False
        self.estop_sent += sent
        return sent

    def _assert_estop(self, reason: F.FaultCode | None = None) -> str:
        """ESTOP: the loop cannot get the drive to DISABLED (no DISABLED status after the DISABLE
        requests, or a failing bus); resent while it stops.  Returns what it did, for the
        fault's event."""
        self._estop_asserted = True
        if any(self._send_estop(reason) for _ in range(_SAFE_STOP_ROUNDS)):
            return "ESTOP sent"
        return "ESTOP could not be sent (the drive's command watchdog stops it)"

    def _internal_error(self, exc: Exception) -> None:
        """The loop thread's guard: make the drive safe, then record the cause."""
        for round_ in range(_SAFE_STOP_ROUNDS):  # each send may fail on its own
            self.drive.safe_stop(self._cycle)  # zero force and disable, each send on its own
            if round_ + 1 < _SAFE_STOP_ROUNDS:
                time.sleep(self.period_ns / 1e9)
        message = f"loop stopped by {type(exc).__name__}: {exc}"
        try:
            self._fail(F.FaultCode.INTERNAL, message)
        except Exception:  # noqa: BLE001 - the log itself may be what failed
            self.log = None
            self._fail(F.FaultCode.INTERNAL, message)
        self.status.phase = _DONE

    def summary(self) -> ControllerSummary:
        intake, counters, stats, skipped = self.intake, self.counters, self.stats, self.timer.skipped
        checkers: list[Any] = [*intake.decoder.checkers.values(), *intake.cycle_decoder.checkers.values()]
        return ControllerSummary(
            rate_hz=self.rate_hz, observer_kind=self.compute.kind, cycles=stats.count,
            running_cycles=self._cycle - self.sequencer.run_start_cycle if self.sequencer.run_start_cycle else 0,
            missed_cycles=skipped, missed_cycle_fraction=skipped / max(1, stats.count + skipped),
            overruns=stats.overruns, frames_ok=counters.frames_ok, frames_lost=counters.frames_lost,
            frames_bad=counters.frames_bad, sensor_misses=counters.sensor_misses,
            held_samples=counters.held_samples,
            duplicate_frames=counters.duplicates, foreign_master_frames=intake.foreign.frames,
            late_commands=self.late_commands,
            lockstep=self.cfg.rig.lockstep, lockstep_waits=intake.lockstep_waits,
            send_errors=self.send_errors, receive_errors=self.receive_errors,
            e2e_lost=sum(c.lost for c in checkers), e2e_repeated=sum(c.repeated for c in checkers),
            fault=None if self.fault is None else self.fault.name,
            fault_message=None if self.fault is None else self.fault.message,
            log_failure=self.recorder.log_failure, final_v_hat=self.status.v_hat, event_counts=self.eventlog.counts(),
            realtime=self.realtime_report, timing=stats.summary(), drive=self.drive.summary(),
            estop_sent=self.estop_sent, reference=self.stage.mode,
            reference_m=self.stage.reference_m if self.stage.samples or self.stage.mode == "absolute" else None,
            arming_span_m=self.stage.span_m,
            tuned=list(self.tuned), law=self.compute.law_name, stalls=self.stall_recorder.report())


def _echoes(bus: can.BusABC) -> int:
    """Copies of each sent frame the bus hands back: udp_multicast always echoes (one)."""
    echoes = "udp_multicast" in type(bus).__module__ or getattr(bus, "receive_own_messages", False)
    return 1 if echoes else 0


def open_controller_log(path: Any, rig_cfg: Config, bus_spec: str, *, excitation: Any = None,
                        **options: Any) -> Any:
    """The MCAP log of a live run: the rig config (the rate and Δt the loop ran at),
    the observer grid for ``/observer/shape`` and the run's metadata; ``options`` go to
    :class:`~beamrig.log.writer.LogWriter` (e.g. ``overwrite``)."""
    import numpy as np

    from ..log.writer import LogWriter
    from ..observer import observer_kind

    key = f"eps={rig_cfg.model.eps:.12g},nodes={rig_cfg.nodes},method={rig_cfg.observer.kernel_method}"
    return LogWriter(path, rig_cfg, shape_x=np.linspace(0.0, 1.0, rig_cfg.nodes),
                     metadata={"bus": bus_spec, "node": "controller", "kernel_cache_key": key,
                               "observer_kind": observer_kind(rig_cfg), "law": rig_cfg.control.law,
                               **(excitation.metadata() if excitation is not None else {})},
                     **options)
