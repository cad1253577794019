"""The simulated plant node: beam model + tip sensor + encoder + drive, on a CAN bus.

It speaks exactly the protocol of ``firmware-protocol/PROTOCOL.md``, as the two
real nodes would: on SYNC it samples and sends TIP_SENSOR (as the tip-sensor node);
the stage drive is a :class:`~beamrig.rig.plant_drive.PlantDrive` of ``rig.drive``
(:data:`beamrig.drives.DRIVE_KINDS`): beamrig's own
(:class:`~beamrig.rig.native_drive.NativePlantDrive`: FORCE_COMMAND, DRIVE_CONTROL,
ESTOP and the controller's heartbeat through the E2E checks into the reference state
machine; BASE_ENCODER and DRIVE_STATUS after the sample) or the simulated CiA 402 drive
(:class:`~beamrig.cia402.plant.Cia402PlantDrive`).  The node adds the stage's soft travel
limit; both nodes send heartbeats and EMCY frames.  Only usable frames
(:data:`beamrig.protocol.e2e.USABLE`) are acted on, ESTOP excepted (its ID alone stops).

Modes
-----
``lockstep``
    Each SYNC advances the model exactly one period (with the force applied over
    the previous cycle), then the new state is sampled: deterministic, the same
    trajectory as the offline simulation.  The period is the one SYNC carries
    (``period_us``): a plant that has not stepped yet rebuilds its model at that
    period (exact: the trajectory starts there); a period that differs after the
    first step is refused — the drive faults ``PERIOD_MISMATCH`` (EMCY detail: the
    SYNC's period) and the event names both rates.
``realtime``
    The model advances on the node's own clock at the configured rate with a
    zero-order hold of the drive's applied force; SYNC only samples.

Watchdog clock
--------------
``watchdog="cycles"`` (the lockstep default) feeds the drive the time of
:class:`~beamrig.rig.sync_clock.SyncClock` — SYNC periods, and bus silence beyond
:data:`~beamrig.rig.sync_clock.LOCKSTEP_STALL_S` — so a host stall of either process does
not trip its 20 ms timeouts; ``watchdog="wall"`` (realtime mode, and a lockstep plant in
``tools/bench``) keeps the host's monotonic clock, as the drive's firmware does.

Safety of the node itself: an exception while serving puts the drive in FAULT
``INTERNAL`` (disabled, zero applied force), is reported on the bus (EMCY, one
DRIVE_STATUS) and as an event, and ends :meth:`PlantNode.run`.  A plant started
by another process (``beamrig demo``) stops when that process is gone
(:mod:`beamrig.rig.lifeline`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any
import can
import numpy as np

from ..config import Config, resolved
from ..drives import drive_kind, load
from ..errors import ConfigError
from ..model.sensors import sensor_chain
from ..model.simulation import PlantModel, make_plant
from ..protocol import frames as F
from ..protocol.codec import Decoder, Encoder
from ..protocol.e2e import USABLE, FrameStatus
from .faults import FaultInjector, FaultPlan
from .lifeline import ParentWatch
from .masters import Seen, StreamWatch
from .loop_config import rig_config
from .node import BusNode
from .plant_drive import PlantDrive
from .scheduler import PeriodicTimer, RealtimeRequest, RealtimeScope
from .stall_recorder import StallRecorder
from .sync_clock import SyncClock
from .events import EventName

__all__ = ["PlantNode", "PlantStats"]

_SYNC, _ESTOP, _COMMAND, _HEARTBEAT = (
    F.FrameKind.SYNC, F.FrameKind.ESTOP, F.FrameKind.FORCE_COMMAND, F.FrameKind.HEARTBEAT)
_CONTROLLER_HEARTBEAT = F.HEARTBEAT[F.Node.CONTROLLER].can_id
#: a frame's bus timestamp is taken as its arrival only within this of now (else an adapter's own clock)
_STAMP_WINDOW_S = 60.0


@dataclass
class PlantStats:
    cycles: int = 0
    commands_ok: int = 0
    commands_bad: int = 0
    frames_bad: int = 0  #: received frames not usable (CRC, length, counter, range, format)
    steps_skipped: int = 0  #: realtime mode: model steps the node's clock skipped
    longest_stall_steps: int = 0  #: realtime mode: most steps skipped at once (a host stall)
    bus_errors: int = 0  #: failed sends and receives (e.g. the interface went down)


class PlantNode(BusNode):
    """Run the simulated plant on ``bus`` until :meth:`stop` or ``duration``.

    Parameters
    ----------
    cfg : Config
        The run's config.
    bus : can.BusABC
        Any python-can bus (see :func:`beamrig.protocol.bus.open_bus`).
    rate_hz : float, optional
        Model step rate (default ``rig.rate_hz``); in lockstep mode the SYNC period
        rules (module docstring).
    mode : {"lockstep", "realtime"}
    faults : FaultPlan, optional
        Applied to every frame the node sends.
    noise : tuple of float, optional
        Gaussian σ (SI) added to w(0) [m], φ(0) [rad], W [m] before encoding.
    scheme : {"energy", "paper"}
        Plant discretisation (default: the energy-conserving one).
    watchdog : {"cycles", "wall"}, optional
        The drive's clock (module docstring); default ``cycles`` in lockstep mode,
        ``wall`` in realtime mode (the only one it takes).

    The stage drive (:attr:`drive`) is the ``plant_drive`` of ``cfg.rig.drive``'s row
    in :data:`beamrig.drives.DRIVE_KINDS`; it reaches the node through the public methods
    of :class:`~beamrig.rig.plant_drive.PlantHost` (``send`` … ``count_command``).
    """

    def __init__(self, cfg: Config, bus: can.BusABC, *, rate_hz: float | None = None,
                 mode: str = "lockstep", faults: FaultPlan | None = None,
                 noise: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 scheme: str = "energy", send_tip_rate: bool = False,
                 watchdog: str | None = None) -> None:
        if mode not in ("lockstep", "realtime"):
            raise ValueError(f"mode must be lockstep or realtime, got {mode!r}")
        watchdog = watchdog or ("cycles" if mode == "lockstep" else "wall")
        if watchdog not in ("cycles", "wall") or (watchdog == "cycles" and mode == "realtime"):
            raise ValueError(f"watchdog must be cycles (lockstep mode) or wall, got {watchdog!r}")
        self.watchdog = watchdog
        self._clock = SyncClock() if watchdog == "cycles" else None
        self._base_cfg = cfg
        self.mode = mode
        self.scheme = scheme
        self._build(rate_hz)
        super().__init__(bus, self.period_s)
        # about the stage's own zero
        self.travel_limit_m = self.scale.length_to_si(resolved(self.cfg.rig.travel_limit, "rig.travel_limit"))
        #: ``plant.encoder_offset_m``: the encoder reads W + this (the drive's travel limit does not)
        self.encoder_offset_m = 0.0 if cfg.plant is None else cfg.plant.encoder_offset_m
        self.sender = FaultInjector(bus, faults or FaultPlan())
        self.noise = noise
        self._rng = np.random.default_rng((faults or FaultPlan()).seed + 1)
        self.send_tip_rate = send_tip_rate
        self.tip_encoder = Encoder(F.Node.TIP_SENSOR)
        self.decoder = Decoder()
        self._stop = threading.Event()
        self._lock = threading.Lock()  # realtime: model stepping vs sampling
        self._cycle = 0  #: the last followed, usable SYNC's cycle
        self._judged_s = 0.0  #: the latest monotonic time the drive was given (run(): frames at their arrival)
        self._next_heartbeat_s = 0.0
        self._parent = ParentWatch.from_environment()
        self.stats = PlantStats()
        self.fault: str | None = None  #: why the node stopped serving (an internal error)
        self.drive_state_at_stop: str | None = None  #: the drive's state when serving ended
        self._stepper_error: Exception | None = None
        self._serving_stalls: StallRecorder | None = None  #: rig.stall_record_ms (run())
        #: set when :meth:`run` serves the bus, after its real-time entry (a full garbage collection,
        #: mlockall: tens of ms): "ready" before it lets a controller start cycling into a plant
        #: that cannot answer yet (a SENSOR_TIMEOUT at start, seen in the bench)
        self.serving = threading.Event()
        self._model_stalls: StallRecorder | None = None
        # one master per bus (rig/masters.py): the SYNC and command streams followed
        self._sync_watch, self._command_watch = StreamWatch(32), StreamWatch(16)
        self.drive: PlantDrive = load(drive_kind(self.cfg.rig.drive).plant_drive)(self)
        self._consumed = (frozenset(F.consumed_ids(F.Node.DRIVE) + F.consumed_ids(F.Node.TIP_SENSOR))
                          | self.drive.own_ids)

    def _build(self, rate_hz: float | None) -> None:
        """The model at ``rate_hz`` (validated: the CFL bound limits the period)."""
        self.cfg = rig_config(self._base_cfg, rate_hz)
        self.scale = self.cfg.scaling
        self.period_s = 1.0 / self.cfg.rig.rate_hz
        self.period_us = round(self.period_s * 1e6)
        make_plant(self.cfg, base="controlled", scheme=self.scheme).step(0.0)  # JIT before serving
        self.plant: PlantModel = make_plant(self.cfg, base="controlled", scheme=self.scheme)
        self.sensors = sensor_chain(self.cfg)  #: ``plant.sensor``: delay, bias, noise, quantisation
        w = self.plant.w
        self.norms: list[float] = [float(np.sqrt(w @ w))]  #: grid norm after every model step
        #: the energy scheme's V_h (the paper scheme has none)
        self._storage: Callable[[], float] | None = getattr(self.plant, "storage", None)
        self.energy_initial = None if self._storage is None else self._storage()

    # ------------------------------------------------------------------ I/O helpers

    def send(self, can_id: int, data: bytes) -> bool:
        """Send one frame (counted, through the fault injection): the drive's way out."""
        return self._send(can_id, data)

    def _transmit(self, msg: can.Message) -> None:
        self.sender.send(msg)

    def _receive(self, timeout: float) -> can.Message | None:
        msg = super()._receive(timeout)
        if self.rx_failing:  # e.g. ENETDOWN: keep serving; the watchdog makes the drive safe
            time.sleep(max(timeout, 0.001))
        return msg

    @property
    def event_lines(self) -> list[str]:
        """The recorded events as printout lines."""
        return [event.line() for event in self.events]

    def _heartbeats(self, now: float) -> None:
        if now < self._next_heartbeat_s:
            return
        self._next_heartbeat_s = now + F.HEARTBEAT_PERIOD_S
        self.drive.heartbeat()
        self._send(self.tip_encoder.heartbeat_id, self.tip_encoder.encode_heartbeat(F.NmtState.OPERATIONAL))
        if self._parent is not None and not self._parent.alive():
            self.event("warning", EventName.ORPHANED, f"parent process {self._parent.pid} is gone: stopping")
            self._stop.set()

    def _supervise(self, now: float) -> None:
        """Drive timeouts and the stage's travel limit, on the node's own clock."""
        self.drive.poll(now)
        self.check_travel()

    def check_travel(self) -> None:
        """Fault the drive beyond the stage's travel limit; then the drive reports what it raised."""
        if abs(self.scale.length_to_si(self.plant.base_position)) > self.travel_limit_m:
            self.drive.raise_fault(F.FaultCode.TRAVEL_LIMIT)
        self.drive.flush()

    def count_command(self, ok: bool) -> None:
        """One force command received, usable (``ok``) or not."""
        if ok:
            self.stats.commands_ok += 1
        else:
            self.stats.commands_bad += 1

    def stage_si(self) -> tuple[float, float]:
        """The stage's position [m] as its encoder reads it (``plant.encoder_offset_m``) and
        its velocity [m/s] now."""
        with self._lock:
            return (self.scale.length_to_si(self.plant.base_position) + self.encoder_offset_m,
                    self.scale.velocity_to_si(self.plant.base_velocity))

    def _sample(self, cycle: int) -> None:
        """Send TIP_SENSOR (and TIP_RATE) for the current model state; then the drive's reply
        (native: BASE_ENCODER and DRIVE_STATUS)."""
        s = self.scale
        with self._lock:
            w0 = self.plant.tip_displacement
            phi0 = self.plant.tip_rotation
            wt0 = self.plant.tip_velocity
            base = self.plant.base_position
            base_v = self.plant.base_velocity
        if self.sensors is not None:  # the config's sensor model (model units), then --noise (SI)
            w0, phi0, base = self.sensors.read(w0, phi0, base)
        sw, sp, sb = self.noise
        if sw or sp or sb:
            dw, dp, db = self._rng.normal(size=3)
            w0 += s.length_from_si(sw * dw)
            phi0 += sp * dp
            base += s.length_from_si(sb * db)
        self._send(F.TIP_SENSOR.can_id, self.tip_encoder.encode_tip_sensor(
            s.length_to_si(w0), phi0, cycle))
        if self.send_tip_rate:
            self._send(F.TIP_RATE.can_id, self.tip_encoder.encode_tip_rate(
                s.velocity_to_si(wt0), cycle))
        self.drive.sync_reply(cycle, (s.length_to_si(base) + self.encoder_offset_m, s.velocity_to_si(base_v)))

    def step_model(self) -> None:
        """One model period with the force the drive applies now."""
        force = self.scale.force_from_si(self.drive.force_n)
        with self._lock:
            self.plant.step(force)
            w = self.plant.w
            self.norms.append(float(np.sqrt(w @ w)))
        self.stats.cycles += 1

    def summary(self) -> dict[str, Any]:
        """The plant's own truth: settling of its grid norm (46), energy, drive state."""
        from ..model.beam import settling_time

        norms = np.array(self.norms)
        t = np.arange(norms.size) * self.period_s
        out = {
            "cycles": self.stats.cycles,
            "rate_hz": self.cfg.rig.rate_hz,
            "commands_ok": self.stats.commands_ok,
            "commands_bad": self.stats.commands_bad,
            "frames_bad": self.stats.frames_bad,
            "drive_state": self.drive.state.name,
            "drive_fault": self.drive.fault.name,
            "drive_state_at_stop": self.drive_state_at_stop,
            "mode": self.mode,
            "scheme": self.scheme,
            "steps_skipped": self.stats.steps_skipped,
            "foreign_syncs": self._sync_watch.foreign,
            "foreign_commands": self._command_watch.foreign,
            "longest_stall_s": self.stats.longest_stall_steps * self.period_s,
            "duration_s": float(t[-1]) if t.size else 0.0,
            "settling_time_s": _finite_or_none(settling_time(t, norms)) if norms.size > 1 else None,
            "initial_l2_norm": float(norms[0]) if norms.size else None,
            "final_l2_norm": float(norms[-1]) if norms.size else None,
            "faults_injected": dict(self.sender.counts),
            "fault": self.fault,
            "events": self.event_lines,
            "event_counts": self.eventlog.counts(),
            "stalls": self.stall_report(),
        }
        if self._storage is not None:
            out["energy_initial"] = self.energy_initial
            out["energy_final"] = self._storage()
        out.update(self.drive.summary())
        return out

    # ------------------------------------------------------------------ frame handling

    def drive_time(self, wall_s: float, sync_period_s: float = 0.0) -> float:
        """The drive's time at wall time ``wall_s`` (a usable SYNC of the drive's: its period)."""
        clock = self._clock
        if clock is None:
            return wall_s
        return clock.sync(wall_s, sync_period_s) if sync_period_s else clock.now(wall_s)

    def _handle(self, msg: can.Message, wall_s: float) -> None:
        can_id = msg.arbitration_id
        if msg.is_error_frame or can_id not in self._consumed:
            return  # our own echo (udp_multicast) or someone else's frame
        if msg.is_extended_id or msg.is_remote_frame or msg.is_fd:
            self.stats.frames_bad += 1  # the protocols are classic, 11-bit, data frames only
            return
        if can_id in self.drive.own_ids:
            self.drive.on_raw(can_id, bytes(msg.data), wall_s)
            return
        kind, values, status = self.decoder.decode(can_id, msg.data)
        usable = status in USABLE
        # a REPEATED counter too: a twin master's identical frame is one (rig/masters.py)
        watched = usable or status is FrameStatus.REPEATED
        # (a watched or usable frame has values: the `values is not None` tests below say so to mypy)
        if (kind is _SYNC and watched and values is not None
                and self._foreign(self._sync_watch, int(values[0]), "SYNC")):
            self._foreign_sync(int(values[0]))  # not on this plant's clock, drive's or model's
            return
        if kind is _ESTOP:
            self.drive.on_frame(kind, values, status, self.drive_time(wall_s))
            return
        if not usable:
            self.stats.frames_bad += 1
        if kind is _COMMAND:  # the drive judges unusable commands itself (watchdog, range)
            if (watched and values is not None
                    and self._foreign(self._command_watch, int(values[1]), "FORCE_COMMAND")):
                self.stats.commands_bad += 1
                return  # another master's command: never applied
            self.drive.on_frame(kind, values, status, self.drive_time(wall_s))
            self.count_command(usable)
        elif not usable or values is None or (kind is _HEARTBEAT and can_id != _CONTROLLER_HEARTBEAT):
            return
        elif kind is _SYNC:
            self._on_sync(wall_s, values[0], values[1])
        else:  # DRIVE_CONTROL, the controller's heartbeat
            self.drive.on_frame(kind, values, status, self.drive_time(wall_s))

    def _foreign(self, watch: StreamWatch, counter: int, what: str) -> bool:
        """Whether a frame is another master's; a second master faults the drive while it lasts."""
        followed = watch.last
        foreign = watch.feed(counter) is Seen.FOREIGN
        if watch.second and self.drive.state is not F.DriveState.FAULT:
            self.event("error", EventName.SECOND_MASTER,
                       f"two {what} streams on the bus (counter {counter} beside {followed}): "
                       "a second master; drive faulted")
            self.drive.raise_fault(F.FaultCode.SECOND_MASTER, counter & 0xFFFF)
            self.drive.flush()
        return foreign

    def _foreign_sync(self, cycle: int) -> None:
        """Another master's SYNC: the model never steps on it (a lockstep plant stepped twice
        per period); its sender gets the drive's status, so it sees the fault."""
        if self.mode == "realtime":
            self._sample(cycle)  # the model runs on its own clock: a sample changes nothing
        else:
            self.drive.sync_reply(cycle, None)

    def _on_sync(self, wall_s: float, cycle: int, period_us: int) -> None:
        self._cycle = cycle
        on_clock = self.drive.on_sync(wall_s, cycle, period_us)  # lockstep: a native drive steps
        self.check_travel()  # the watchdogs run after the queue is drained (run())
        if on_clock:
            self._sample(cycle)
        else:
            self.drive.sync_reply(cycle, None)  # no measurements: the model is not on the SYNC's clock

    def accepts_period(self, period_us: int) -> bool:
        """Lockstep: whether the model steps at ``period_us``: the model's period, or adopted
        before the first step; else PERIOD_MISMATCH is raised on the drive."""
        return period_us == self.period_us or self._adopt_period(period_us)

    def _adopt_period(self, period_us: int) -> bool:
        """Step the SYNC's period if that is exact (nothing stepped yet), else refuse it."""
        if self.stats.cycles == 0:
            old = self.cfg.rig.rate_hz
            try:
                self._build(1e6 / period_us)
            except ConfigError as exc:
                reason = str(exc)
            else:
                self.event("info", EventName.PERIOD, f"lockstep model step set to the SYNC period "
                           f"{period_us} us ({1e6 / period_us:g} Hz; configured {old:g} Hz)")
                return True
        else:
            reason = "the model has already stepped at its own period"
        if self.drive.state is not F.DriveState.FAULT:
            self.event("error", EventName.PERIOD_MISMATCH,
                       f"SYNC period {period_us} us ({1e6 / period_us:g} Hz) differs from the "
                       f"model step {self.period_us} us ({self.cfg.rig.rate_hz:g} Hz): {reason}")
        self.drive.raise_fault(F.FaultCode.PERIOD_MISMATCH, period_us)
        return False

    # ------------------------------------------------------------------ run

    def stop(self) -> None:
        self._stop.set()

    def _realtime_scope(self) -> RealtimeScope:
        """The loop's optional real-time settings (the model thread inherits them)."""
        rt = self.cfg.rig
        return RealtimeScope(RealtimeRequest(priority=rt.realtime_priority, cpu=rt.cpu, lock_memory=rt.lock_memory),
                             latency_us=rt.cpu_dma_latency_us)

    def check_realtime(self) -> None:
        """With ``rig.require_realtime``: raise RealtimeRefusedError naming each setting the
        OS refuses (tried and undone), so the plant does not start; else nothing."""
        if self.cfg.rig.require_realtime:
            self._realtime_scope().check_granted()

    def run(self, duration_s: float | None = None) -> PlantStats:
        """Serve the bus until stopped, ``duration_s`` elapsed or an internal error.

        Never raises for what happens while serving: an exception makes the drive safe
        (FAULT ``INTERNAL``: disabled, zero force), is reported and ends the run.
        """
        realtime = self._realtime_scope()
        self.check_realtime()
        lines = realtime.enter()  # left in the finally below: nothing leaks into the caller
        self.event("info", EventName.REALTIME, "; ".join(lines))  # one event: the log keeps one a second
        t_end = None if duration_s is None else time.monotonic() + duration_s
        # wake at least twice a period so the watchdog fires on time even when nothing arrives
        poll_s = min(0.002, self.period_s / 2)
        stepper = None
        serving = self._serving_stalls = StallRecorder("plant-serving", self.cfg.rig.stall_record_ms,
                                                       expected_ms=poll_s * 1e3, counts_items=True)
        try:
            serving.start()
            if self.mode == "realtime":
                stepper = threading.Thread(target=self._realtime_steps, name="plant-model", daemon=True)
                stepper.start()
                serving.watch(stepper)
            self.serving.set()
            while not self._stop.is_set():
                serving.tick()
                now = time.monotonic()
                if t_end is not None and now >= t_end:
                    break
                self._heartbeats(now)
                msg = self._receive(poll_s)
                # Handle everything queued before judging the peer, each frame at its arrival
                # on the bus (as a drive stamps it), not when this process got to it: a stall
                # of this process (it is a simulation on a general-purpose OS) must not look
                # like a silent controller to the drive's watchdog.
                epoch_offset_s = time.time() - time.monotonic()
                while msg is not None:
                    self._handle(msg, self._arrival_s(msg, epoch_offset_s))
                    serving.items += 1
                    msg = self._receive(0.0)
                now = self._judged_s = max(self._judged_s, time.monotonic())
                self.sender.flush_delayed(now)
                self._supervise(self.drive_time(now))  # the watchdog runs, SYNC or not
        except Exception as exc:  # noqa: BLE001 - the guard of the serving thread
            self._internal_error(exc)
        finally:
            self._stop.set()
            if stepper is not None:
                stepper.join(timeout=1.0)
            if self._stepper_error is not None and self.fault is None:
                self._internal_error(self._stepper_error)
            realtime.exit()
            serving.close()
            self._power_off()
            self.stats.bus_errors = self.send_errors + self.receive_errors
            self.eventlog.flush()
        return self.stats

    def _arrival_s(self, msg: can.Message, epoch_offset_s: float) -> float:
        """When ``msg`` reached the bus, on the monotonic clock: its bus timestamp (python-can's:
        the kernel's receive time, or the virtual bus's send time; seconds since the epoch)
        shifted by ``epoch_offset_s``, never later than now and never before a time the drive
        was already given (the drive's clock does not run back).  Now when the frame has no
        such stamp (none, or an adapter's own clock: not within a minute of the epoch's now)."""
        now = time.monotonic()
        arrival = msg.timestamp - epoch_offset_s
        if not now - _STAMP_WINDOW_S <= arrival <= now:
            arrival = now
        self._judged_s = max(self._judged_s, arrival)
        return self._judged_s

    def stall_report(self) -> list[dict[str, object]]:
        """``rig.stall_record_ms``: the serving and model threads' late iterations (after :meth:`run`)."""
        return [stall for recorder in (self._serving_stalls, self._model_stalls) if recorder is not None
                for stall in recorder.report()]

    def _power_off(self) -> None:
        """The node stops serving: an ENABLED drive is disabled (zero force), as the bench
        drive is when its power goes; what it was at the stop stays in the summary."""
        state = self.drive.state
        self.drive_state_at_stop = state.name
        if state is F.DriveState.ENABLED:
            self.drive.disable()
            self.event("warning", EventName.DISABLED_AT_STOP,
                       "the plant stopped with its drive ENABLED (its master never disabled it): "
                       "disabled, zero force")

    def _internal_error(self, exc: Exception) -> None:
        """Drive safe first (FAULT: disabled, zero force), then tell the bus and the log."""
        self.fault = f"{type(exc).__name__}: {exc}"
        self.drive.raise_fault(F.FaultCode.INTERNAL)  # zero force whatever its state
        self.event("error", EventName.INTERNAL, f"plant stopped by {self.fault}")
        try:
            self.drive.flush()
            self.drive.sync_reply(self._cycle, None)
        except Exception:  # noqa: BLE001 - the bus may be what failed; the drive is safe
            pass

    def _realtime_steps(self) -> None:
        timer = PeriodicTimer(round(self.period_s * 1e9), spin_ns=0)
        timer.start()
        stats = self.stats
        stalls = self._model_stalls = StallRecorder("plant-model", self.cfg.rig.stall_record_ms,
                                                    expected_ms=self.period_s * 1e3)
        stalls.start()
        try:
            while not self._stop.is_set():
                before = timer.skipped
                timer.wait()
                stalls.tick()
                stats.longest_stall_steps = max(stats.longest_stall_steps, timer.skipped - before)
                stats.steps_skipped = timer.skipped
                self.step_model()
        except Exception as exc:  # noqa: BLE001 - handed to the serving thread's guard
            self._stepper_error = exc
            self._stop.set()
        finally:
            stalls.close()
        self.stats.steps_skipped = timer.skipped


def _finite_or_none(value: float) -> float | None:
    """A settling time for JSON: None when the norm had not settled at the end (nan)."""
    return value if np.isfinite(value) else None
