"""The controller node: one fixed-rate loop, SYNC → measurements → observer → force command.

Each cycle (period T, deadlines from ``firmware-protocol/PROTOCOL.md``):

1. wake at the absolute deadline (sleep-then-spin), send SYNC;
2. collect this cycle's TIP_SENSOR, BASE_ENCODER and DRIVE_STATUS until
   ``rig.collect_window``·T, each E2E-checked by the decoder;
3. step the observer with w(0), φ(0), W (model units; a missing sample holds the
   last one so the observer stays on the clock);
4. U = −c0·ŵ(1) − c1·ŵ_t(1), slew-limited and saturated; send FORCE_COMMAND;
5. record lateness, sensor-to-command latency, compute time, frame counts.

Phases: ``arming`` (zero commands until the drive is armed, then ENABLE until it
reports ENABLED), ``running``, ``stopping`` (zero force, DISABLE until the drive
confirms), ``done``.  Faults (sensor timeout, non-finite state, travel limit,
drive fault, e-stop, enable refused, bus error) are events with a cause; each
moves the loop to ``stopping``.

Nothing on the loop thread allocates beyond small temporaries, compiles, prints
or touches disk: the kernel is solved (or loaded) and the observer JIT-compiled
in the constructor, codecs are built there, and logging goes through
:class:`beamrig.log.writer.LogWriter`'s non-blocking hand-off.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass, field

import can

from ..config import Config
from ..control import PassivityLaw
from ..protocol import frames as F
from ..protocol.bus import frame_message
from ..protocol import codec
from ..protocol.codec import Decoder, Encoder
from ..protocol.e2e import FrameStatus
from ..units import Scaling
from .control_step import ControlStep
from .cycle_stats import CycleStats
from .loop_config import rig_config
from .scheduler import PeriodicTimer, RealtimeRequest, apply_realtime, freeze_heap

_USABLE = (FrameStatus.OK, FrameStatus.WRONG_SEQUENCE)
_TIP, _BASE, _STATUS = 1, 2, 4  #: the frames each cycle waits for
_ALL_FRAMES = _TIP | _BASE | _STATUS
_CYCLE_KINDS = (F.FrameKind.TIP_SENSOR, F.FrameKind.BASE_ENCODER, F.FrameKind.DRIVE_STATUS,
                F.FrameKind.TIP_RATE)
ENABLE_TIMEOUT_S = 2.0  #: arming + enabling (first samples, armed, ENABLED) must finish in this time
STOP_CYCLES = 20  #: cycles of zero force / DISABLE before the loop ends
#: Step record ``phase`` codes; the law is active only in ``running``.
PHASES = {"arming": 0, "running": 1, "stopping": 2, "done": 3}


@dataclass(frozen=True)
class Event:
    t: float  #: seconds since the loop started
    level: str  #: "info", "warning", "error"
    name: str
    message: str


@dataclass
class Counters:
    frames_ok: int = 0
    frames_lost: int = 0
    frames_bad: int = 0
    sensor_misses: int = 0
    send_errors: int = 0


@dataclass
class LiveStatus:
    """What the CLI's status line shows; written by the loop, read by the main thread."""

    cycle: int = 0
    phase: str = "arming"
    u_n: float = 0.0
    v_hat: float = 0.0
    frames_lost: int = 0
    events: deque = field(default_factory=lambda: deque(maxlen=1000))


class ControllerNode:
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
                 duration_s: float | None = None, log=None, kernel_cache_dir=None) -> None:
        self.cfg = rig_config(cfg, rate_hz)
        self.bus = bus
        self.log = log
        self.duration_s = duration_s
        self.scale = Scaling.from_config(self.cfg)
        self.rate_hz = self.cfg.rig.rate_hz
        self.period_ns = round(1e9 / self.rate_hz)
        self.period_us = round(self.period_ns / 1000)
        if not 1 <= self.period_us <= 0xFFFF:
            from ..errors import ConfigError
            raise ConfigError(f"rig.rate_hz: {self.rate_hz} gives a period outside 1..65535 µs")
        # V̂ is for people (status line, log), not for the law: ~100 Hz is plenty
        self.compute = ControlStep(self.cfg, kernel_cache_dir=kernel_cache_dir,
                                   energy_every=max(1, round(self.rate_hz / 100)))
        codec.warm_up()
        self.encoder = Encoder(F.Node.CONTROLLER)
        self.decoder = Decoder()
        self._consumed = frozenset(F.consumed_ids(F.Node.CONTROLLER))
        self._tip_checker = self.decoder.checkers[F.FrameKind.TIP_SENSOR]
        self._base_checker = self.decoder.checkers[F.FrameKind.BASE_ENCODER]
        self._status_checker = self.decoder.checkers[F.FrameKind.DRIVE_STATUS]
        self._cycle = 0  #: the SYNC cycle in progress
        self.timer = PeriodicTimer(self.period_ns, round(self.cfg.rig.spin_us * 1000))
        self._collect_ns = round(self.cfg.rig.collect_window * self.period_ns)
        self._enable_timeout_cycles = round(ENABLE_TIMEOUT_S * self.rate_hz)
        cycles = (duration_s or 600.0) * self.rate_hz + self._enable_timeout_cycles + STOP_CYCLES
        self.stats = CycleStats(int(min(cycles, 10 * 60 * self.rate_hz)))
        self.counters = Counters()
        self.status = LiveStatus()
        self.events: list[Event] = []
        self.fault: Event | None = None
        self._stop = threading.Event()
        self._t0_ns = 0
        self.realtime_report: list[str] = []
        # latest decoded measurements (SI) and drive state
        self._w0 = self._phi0 = self._base = 0.0
        self._wt0 = math.nan
        self._drive_state = -1
        self._drive_fault = 0
        self._drive_armed = False
        self._status_age = 0
        self._missing = 0
        self._sampling = False  # the sensor timeout starts counting after the first sample

    # ------------------------------------------------------------------ events

    def _event(self, level: str, name: str, message: str) -> None:
        t = (time.monotonic_ns() - self._t0_ns) / 1e9 if self._t0_ns else 0.0
        ev = Event(t, level, name, message)
        self.events.append(ev)
        self.status.events.append(ev)
        if self.log is not None:
            self.log.event(level, name, message)

    def _fail(self, code: F.FaultCode, message: str) -> None:
        if self.fault is None:
            self._event("error", code.name, message)
            self.fault = self.events[-1]
        self.status.phase = "stopping"

    def stop(self) -> None:
        """Request a safe stop (zero force, disable); safe to call from any thread."""
        self._stop.set()

    # ------------------------------------------------------------------ bus I/O

    def _send(self, can_id: int, data: bytes) -> None:
        msg = frame_message(can_id, data)
        try:
            self.bus.send(msg, timeout=0.0005)
        except can.CanError as exc:
            self.counters.send_errors += 1
            if self.counters.send_errors == 1 or self.counters.send_errors % 1000 == 0:
                self._event("warning", "SEND_ERROR", f"send of 0x{can_id:03X} failed: {exc}")
            return
        if self.log is not None:
            self.log.frame("tx", msg)

    def _drain(self) -> None:
        """Take every frame queued before this cycle's SYNC goes out.

        They answer an earlier SYNC (a reply that missed its collect window, or
        traffic queued while the loop was starting): their values are the newest
        known, and reading them now keeps the queue short.  Whether a reply counts
        for a cycle is decided by its alive counter (:meth:`_dispatch`).
        """
        try:
            while (msg := self.bus.recv(timeout=0.0)) is not None:
                self._dispatch(msg)
        except (can.CanError, OSError) as exc:
            self._fail(F.FaultCode.INTERNAL, f"bus receive failed: {exc}")

    def _collect(self, deadline_ns: int) -> tuple[int, int]:
        """Receive this cycle's frames, until all are in or the collect deadline passes.

        Returns which of them arrived (``_TIP | _BASE | _STATUS`` bits) and when the last
        measurement did (monotonic ns).
        """
        got = 0
        last_rx = 0
        bus = self.bus
        try:
            until = deadline_ns + self._collect_ns
            busy = self.cfg.rig.busy_poll
            while got != _ALL_FRAMES:
                remaining = until - time.monotonic_ns()
                if remaining <= 0:
                    break
                msg = bus.recv(timeout=0.0 if busy else remaining / 1e9)
                if msg is None:
                    if busy:
                        continue
                    break
                new = self._dispatch(msg)
                if new & (_TIP | _BASE):
                    last_rx = time.monotonic_ns()
                got |= new
        except (can.CanError, OSError) as exc:  # e.g. ENETDOWN: the interface went down
            self._fail(F.FaultCode.INTERNAL, f"bus receive failed: {exc}")
        return got, last_rx

    def _dispatch(self, msg: can.Message) -> int:
        """Decode one frame and take its values; return which cycle frames it was."""
        counters = self.counters
        if msg.is_error_frame:
            counters.frames_bad += 1
            self._event("warning", "ERROR_FRAME", f"bus error frame 0x{msg.arbitration_id:X}")
            return 0
        can_id = msg.arbitration_id
        if can_id not in self._consumed:
            return 0  # our own echo (udp_multicast) or a foreign frame
        if self.log is not None:
            self.log.frame("rx", msg)
        kind, values, status = self.decoder.decode(can_id, msg.data)
        if status in _USABLE:
            counters.frames_ok += 1
        elif kind in _CYCLE_KINDS:
            counters.frames_bad += 1
            return 0
        # A SYNC reply's alive counter is its cycle mod 16 (PROTOCOL.md §4): a late reply
        # to an earlier SYNC updates the values but does not complete this cycle.
        if kind == F.FrameKind.TIP_SENSOR:
            self._w0, self._phi0 = values[0], values[1]
            return _TIP if self._tip_checker.last == self._cycle & 0xF else 0
        if kind == F.FrameKind.BASE_ENCODER:
            self._base = values[0]
            return _BASE if self._base_checker.last == self._cycle & 0xF else 0
        if kind == F.FrameKind.DRIVE_STATUS:
            self._drive_state, self._drive_fault = int(values[0]), int(values[1])
            self._drive_armed = bool(values[4])
            return _STATUS if self._status_checker.last == self._cycle & 0xF else 0
        if kind == F.FrameKind.TIP_RATE:
            self._wt0 = values[0]
        elif kind == F.FrameKind.ESTOP:
            self._fail(F.FaultCode.EMERGENCY_STOP, "e-stop frame received")
        elif kind == F.FrameKind.EMCY and values is not None:
            fault = F.FaultCode(values[0]) if values[0] in F.FaultCode._value2member_map_ else values[0]
            self._event("warning", "EMCY", f"node 0x{can_id & 0xF:X}: {getattr(fault, 'name', fault)} "
                        f"({F.Severity(values[1]).name.lower()})")
        return 0

    # ------------------------------------------------------------------ the loop

    def run(self) -> dict:
        """Run until the duration ends, :meth:`stop` is called or a fault; return the summary."""
        rt = self.cfg.rig
        freeze_heap()
        self.realtime_report = apply_realtime(RealtimeRequest(
            priority=rt.realtime_priority, cpu=rt.cpu, lock_memory=rt.lock_memory))
        self._t0_ns = self.timer.start()
        for line in self.realtime_report:
            self._event("info", "REALTIME", line)
        cycle = 0
        run_start_cycle = None
        stop_left = STOP_CYCLES
        # cycle-counted timeouts never drop below the protocol's floor (PROTOCOL.md §7)
        floor_cycles = math.ceil(F.TIMEOUT_FLOOR_S * self.rate_hz)
        sensor_timeout = max(rt.sensor_timeout_cycles, floor_cycles)
        status_timeout = max(F.STATUS_TIMEOUT_CYCLES, floor_cycles)
        heartbeat_every = max(1, round(F.HEARTBEAT_PERIOD_S * self.rate_hz))
        heartbeat_id = self.encoder.heartbeat_id
        travel_limit = rt.travel_limit
        s = self.scale
        compute, stats, counters, status, log = (self.compute, self.stats, self.counters,
                                                 self.status, self.log)
        while True:
            deadline, late_ns = self.timer.wait()
            cycle += 1
            self._drain()  # before SYNC: whatever is queued answers an earlier one
            self._cycle = cycle
            self._send(F.SYNC.can_id, self.encoder.encode_sync(cycle, self.period_us))
            if cycle % heartbeat_every == 1:
                self._send(heartbeat_id, self.encoder.encode_heartbeat(F.NmtState.OPERATIONAL))
            got, last_rx = self._collect(deadline)
            fresh = got & (_TIP | _BASE) == _TIP | _BASE
            got_status = bool(got & _STATUS)
            t_compute = time.monotonic_ns()
            phase = status.phase
            # ---- measurements → observer
            if fresh:
                self._missing = 0
                self._sampling = True
            else:
                self._missing += 1
                counters.sensor_misses += 1
                counters.frames_lost += 1
            self._status_age = 0 if got_status else self._status_age + 1
            was_running = phase == "running"
            compute(self._w0, self._phi0, self._base, self._wt0, was_running)
            v_hat = compute.v_hat
            # ---- supervision
            if phase in ("arming", "running"):
                if self._sampling and self._missing >= sensor_timeout:
                    self._fail(F.FaultCode.SENSOR_TIMEOUT,
                               f"no valid tip-sensor and encoder frames for {self._missing} cycles")
                elif not compute.finite:
                    self._fail(F.FaultCode.NON_FINITE_STATE, "observer state is not finite")
                elif abs(s.length_from_si(self._base)) > travel_limit:
                    self._fail(F.FaultCode.TRAVEL_LIMIT,
                               f"base at {self._base:+.6f} m beyond the travel limit "
                               f"{s.length_to_si(travel_limit):.6f} m")
                elif self._drive_state == F.DriveState.FAULT:
                    self._fail(F.FaultCode.DRIVE_FAULT,
                               f"drive reports FAULT {F.FaultCode(self._drive_fault).name}"
                               if self._drive_fault in F.FaultCode._value2member_map_
                               else f"drive reports FAULT {self._drive_fault}")
                elif self._status_age >= status_timeout and phase == "running":
                    self._fail(F.FaultCode.DRIVE_FAULT,
                               f"no drive status for {self._status_age} cycles")
                elif self._stop.is_set():
                    self._event("info", "STOP", "stop requested")
                    status.phase = "stopping"
            phase = status.phase
            # ---- command (a fault raised above zeroes it in this very cycle)
            if was_running and phase != "running":
                compute.law.reset()
                compute.u = compute.u_n = 0.0
            u, u_n = compute.u, compute.u_n
            t_computed = time.monotonic_ns()
            self._send(F.FORCE_COMMAND.can_id, self.encoder.encode_force_command(u_n, cycle))
            t_sent = time.monotonic_ns()
            # ---- phase transitions (drive enable / disable handshakes)
            if phase == "arming":
                if self._drive_state == F.DriveState.ENABLED:
                    status.phase = "running"
                    run_start_cycle = cycle
                    self._event("info", "ENABLED", f"drive enabled at cycle {cycle}")
                elif self._sampling and self._missing == 0 and self._drive_armed:
                    self._send(F.DRIVE_CONTROL.can_id,
                               self.encoder.encode_drive_control(F.DriveRequest.ENABLE))
                if cycle > self._enable_timeout_cycles and status.phase == "arming":
                    self._fail(F.FaultCode.ENABLE_REJECTED,
                               f"drive not enabled within {ENABLE_TIMEOUT_S:g} s "
                               f"(state {self._drive_state}, samples {'yes' if self._sampling else 'none'})")
            elif phase == "running":
                if self.duration_s is not None and (cycle - run_start_cycle) >= self.duration_s * self.rate_hz:
                    self._event("info", "DONE", f"duration {self.duration_s:g} s reached")
                    status.phase = "stopping"
            elif phase == "stopping":
                if self._drive_state == F.DriveState.ENABLED:
                    self._send(F.DRIVE_CONTROL.can_id,
                               self.encoder.encode_drive_control(F.DriveRequest.DISABLE))
                stop_left -= 1
                if stop_left <= 0 or (self._drive_state != F.DriveState.ENABLED and stop_left < STOP_CYCLES - 2):
                    status.phase = "done"
            # ---- record
            compute_us = (t_computed - t_compute) / 1e3
            latency_us = (t_sent - last_rx) / 1e3 if fresh else math.nan
            overrun = t_sent - deadline > self.period_ns
            stats.record(late_ns / 1e3, latency_us, compute_us, overrun)
            status.cycle, status.u_n, status.v_hat = cycle, u_n, v_hat
            status.frames_lost = counters.frames_lost
            if log is not None:
                log.step(deadline, cycle=cycle, t=(deadline - self._t0_ns) / 1e9,
                         w0_m=self._w0, phi0_rad=self._phi0, base_w_m=self._base, wt0_mps=self._wt0,
                         w0=s.length_from_si(self._w0), phi0=self._phi0,
                         base_w=s.length_from_si(self._base),
                         tip_velocity=compute.observer.tip_velocity_measured,
                         tip_status=0 if got & _TIP else 1, encoder_status=0 if got & _BASE else 1,
                         drive_status=max(self._drive_state, 0), phase=PHASES[phase], u=u, u_n=u_n,
                         saturated=bool(compute.flags & PassivityLaw.SATURATED),
                         slew_limited=bool(compute.flags & PassivityLaw.SLEW_LIMITED),
                         w_hat_1=compute.position, w_hat_t_1=compute.velocity, v_hat=v_hat,
                         lateness_us=late_ns / 1e3, latency_us=latency_us, compute_us=compute_us,
                         frames_ok=counters.frames_ok, frames_lost=counters.frames_lost,
                         frames_bad=counters.frames_bad, overrun=overrun)
                log.shape(compute.observer.shape)
            if status.phase == "done":
                break
        return self.summary()

    def summary(self) -> dict:
        out = {
            "rate_hz": self.rate_hz,
            "cycles": self.stats.count,
            "missed_cycles": self.timer.skipped,
            "missed_cycle_fraction": self.timer.skipped / max(1, self.stats.count + self.timer.skipped),
            "overruns": self.stats.overruns,
            "frames_ok": self.counters.frames_ok,
            "frames_lost": self.counters.frames_lost,
            "frames_bad": self.counters.frames_bad,
            "sensor_misses": self.counters.sensor_misses,
            "send_errors": self.counters.send_errors,
            "e2e_lost": sum(c.lost for c in self.decoder.checkers.values()),
            "e2e_repeated": sum(c.repeated for c in self.decoder.checkers.values()),
            "fault": None if self.fault is None else self.fault.name,
            "fault_message": None if self.fault is None else self.fault.message,
            "final_v_hat": self.status.v_hat,
            "realtime": self.realtime_report,
        }
        out.update(self.stats.summary())
        return out


def open_controller_log(path, rig_cfg: Config, bus_spec: str):
    """The MCAP log of a live run: the rig config (the rate and Δt the loop ran at),
    the observer grid for ``/observer/shape`` and the run's metadata."""
    import numpy as np

    from ..log.writer import LogWriter

    key = f"eps={rig_cfg.model.eps:.12g},nodes={rig_cfg.nodes},method={rig_cfg.observer.kernel_method}"
    return LogWriter(path, rig_cfg, shape_x=np.linspace(0.0, 1.0, rig_cfg.nodes),
                     metadata={"bus": bus_spec, "node": "controller", "kernel_cache_key": key})
