"""The simulated plant node: beam model + tip sensor + encoder + drive, on a CAN bus.

It speaks exactly the protocol of ``firmware-protocol/PROTOCOL.md``, as the two
real nodes would: on SYNC it samples and sends TIP_SENSOR (as the tip-sensor
node), BASE_ENCODER and DRIVE_STATUS (as the drive); it feeds FORCE_COMMAND,
DRIVE_CONTROL, ESTOP and the controller's heartbeat through the E2E checks into
the reference drive state machine
(:class:`beamrig.protocol.drive.DriveStateMachine`), adding the stage's soft
travel limit; both nodes send heartbeats and EMCY frames.

Modes
-----
``lockstep``
    Each SYNC advances the model exactly one period (with the force applied over
    the previous cycle), then the new state is sampled: deterministic, the same
    trajectory as the offline simulation.
``realtime``
    The model advances on the node's own clock at the configured rate with a
    zero-order hold of the drive's applied force; SYNC only samples.
"""

from __future__ import annotations

import dataclasses
import threading
import time

import can
import numpy as np

from ..config import Config
from ..model.simulation import make_plant
from ..protocol import frames as F
from ..protocol.bus import frame_message
from ..protocol import codec
from ..protocol.codec import Decoder, Encoder
from ..protocol.drive import DriveStateMachine
from ..protocol.e2e import FrameStatus
from ..units import Scaling
from .faults import FaultInjector, FaultPlan
from .loop_config import rig_config
from .scheduler import PeriodicTimer, freeze_heap

_USABLE = (FrameStatus.OK, FrameStatus.WRONG_SEQUENCE)


@dataclasses.dataclass
class PlantStats:
    cycles: int = 0
    commands_ok: int = 0
    commands_bad: int = 0
    steps_skipped: int = 0  #: realtime mode: model steps the node's clock skipped
    bus_errors: int = 0  #: failed sends and receives (e.g. the interface went down)


class PlantNode:
    """Run the simulated plant on ``bus`` until :meth:`stop` or ``duration``.

    Parameters
    ----------
    cfg : Config
        The run's config; ``rig.rate_hz`` fixes the model step.
    bus : can.BusABC
        Any python-can bus (see :func:`beamrig.protocol.bus.open_bus`).
    mode : {"lockstep", "realtime"}
    faults : FaultPlan, optional
        Applied to every frame the node sends.
    noise : tuple of float, optional
        Gaussian σ (SI) added to w(0) [m], φ(0) [rad], W [m] before encoding.
    scheme : {"energy", "paper"}
        Plant discretisation (default: the energy-conserving one).
    """

    def __init__(self, cfg: Config, bus: can.BusABC, *, mode: str = "lockstep",
                 faults: FaultPlan | None = None, noise: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 scheme: str = "energy", send_tip_rate: bool = False) -> None:
        if mode not in ("lockstep", "realtime"):
            raise ValueError(f"mode must be lockstep or realtime, got {mode!r}")
        self.cfg = rig_config(cfg)
        self.mode = mode
        self.bus = bus
        self.scale = Scaling.from_config(self.cfg)
        self.period_s = 1.0 / self.cfg.rig.rate_hz
        make_plant(self.cfg, base="controlled", scheme=scheme).step(0.0)  # JIT before serving
        codec.warm_up()
        self.plant = make_plant(self.cfg, base="controlled", scheme=scheme)
        self.drive = DriveStateMachine()
        self.travel_limit_m = self.scale.length_to_si(self.cfg.rig.travel_limit)
        self.sender = FaultInjector(bus, faults or FaultPlan())
        self.noise = noise
        self._rng = np.random.default_rng((faults or FaultPlan()).seed + 1)
        self.send_tip_rate = send_tip_rate
        self.tip_encoder = Encoder(F.Node.TIP_SENSOR)
        self.drive_encoder = Encoder(F.Node.DRIVE)
        self.decoder = Decoder()
        self._consumed = frozenset(F.consumed_ids(F.Node.DRIVE) + F.consumed_ids(F.Node.TIP_SENSOR))
        self._stop = threading.Event()
        self._lock = threading.Lock()  # realtime: model stepping vs sampling
        self._synced = False
        self._next_heartbeat_s = 0.0
        self.stats = PlantStats()
        self.events: list[str] = []
        w = self.plant.w
        self.norms: list[float] = [float(np.sqrt(w @ w))]  #: grid norm after every model step

    # ------------------------------------------------------------------ I/O helpers

    def _send(self, can_id: int, data: bytes) -> None:
        try:
            self.sender.send(frame_message(can_id, data))
        except (can.CanError, OSError) as exc:  # a full or downed bus drops the frame;
            self._bus_error(exc)                  # the receivers' E2E checks see the gap

    def _receive(self, timeout: float) -> can.Message | None:
        try:
            return self.bus.recv(timeout=timeout)
        except (can.CanError, OSError) as exc:  # e.g. ENETDOWN: keep serving; the
            self._bus_error(exc)                # watchdog makes the drive safe
            time.sleep(max(timeout, 0.001))
            return None

    def _bus_error(self, exc: Exception) -> None:
        self.stats.bus_errors += 1
        if self.stats.bus_errors == 1 or self.stats.bus_errors % 1000 == 0:
            self.events.append(f"bus error ({self.stats.bus_errors}): {exc}")

    def _heartbeats(self, now: float) -> None:
        if now < self._next_heartbeat_s:
            return
        self._next_heartbeat_s = now + F.HEARTBEAT_PERIOD_S
        state = F.NmtState.OPERATIONAL
        self._send(self.drive_encoder.heartbeat_id, self.drive_encoder.encode_heartbeat(state))
        self._send(self.tip_encoder.heartbeat_id, self.tip_encoder.encode_heartbeat(state))

    def _supervise(self, now: float) -> None:
        """Drive timeouts and the stage's travel limit, on the node's own clock."""
        self.drive.poll(now)
        self._check_travel()

    def _check_travel(self) -> None:
        if abs(self.scale.length_to_si(self.plant.base_position)) > self.travel_limit_m:
            self.drive.raise_fault(F.FaultCode.TRAVEL_LIMIT)
        if self.drive.events:
            self._flush_drive_events()

    def _flush_drive_events(self) -> None:
        for fault, severity, detail, at_cycle in self.drive.events:
            self.events.append(f"drive {severity.name.lower()}: {fault.name} (detail {detail}, "
                               f"cycle {at_cycle})")
            self._send(self.drive_encoder.emcy_id,
                       self.drive_encoder.encode_emcy(fault, severity, detail, at_cycle))
        self.drive.events.clear()

    def _sample(self, cycle: int) -> None:
        """Send TIP_SENSOR, BASE_ENCODER and DRIVE_STATUS for the current model state."""
        s = self.scale
        with self._lock:
            w0 = self.plant.tip_displacement
            phi0 = self.plant.tip_rotation
            wt0 = self.plant.tip_velocity
            base = self.plant.base_position
            base_v = self.plant.base_velocity
        sw, sp, sb = self.noise
        if sw or sp or sb:
            dw, dp, db = self._rng.normal(size=3)
            w0 += sw * dw / s.length_m
            phi0 += sp * dp
            base += sb * db / s.length_m
        self._send(F.TIP_SENSOR.can_id, self.tip_encoder.encode_tip_sensor(
            s.length_to_si(w0), phi0, cycle))
        if self.send_tip_rate:
            self._send(F.TIP_RATE.can_id, self.tip_encoder.encode_tip_rate(
                s.velocity_to_si(wt0), cycle))
        self._send(F.BASE_ENCODER.can_id, self.drive_encoder.encode_base_encoder(
            s.length_to_si(base), s.velocity_to_si(base_v), cycle))
        state, fault, force, limited, armed = self.drive.status_values()
        self._send(F.DRIVE_STATUS.can_id, self.drive_encoder.encode_drive_status(
            state, fault, force, limited=limited, armed=armed, cycle=cycle))

    def _advance(self) -> None:
        force = self.scale.force_from_si(self.drive.force_n)
        with self._lock:
            self.plant.step(force)
            w = self.plant.w
            self.norms.append(float(np.sqrt(w @ w)))
        self.stats.cycles += 1

    def summary(self) -> dict:
        """The plant's own truth: settling of its grid norm (46), energy, drive state."""
        from ..model.beam import settling_time

        norms = np.array(self.norms)
        t = np.arange(norms.size) * self.period_s
        out = {
            "cycles": self.stats.cycles,
            "commands_ok": self.stats.commands_ok,
            "commands_bad": self.stats.commands_bad,
            "drive_state": F.DriveState(self.drive.state).name,
            "drive_fault": F.FaultCode(self.drive.fault).name,
            "settling_time_s": settling_time(t, norms) if norms.size > 1 else None,
            "initial_l2_norm": float(norms[0]) if norms.size else None,
            "final_l2_norm": float(norms[-1]) if norms.size else None,
            "faults_injected": dict(self.sender.counts),
            "events": list(self.events),
        }
        if hasattr(self.plant, "storage"):
            out["energy_final"] = self.plant.storage()
        return out

    # ------------------------------------------------------------------ frame handling

    def _handle(self, msg: can.Message, now: float) -> None:
        if msg.is_error_frame or msg.arbitration_id not in self._consumed:
            return  # our own echo (udp_multicast) or someone else's frame
        kind, values, status = self.decoder.decode(msg.arbitration_id, msg.data)
        drive = self.drive
        if kind == F.FrameKind.ESTOP:
            drive.on_estop(now)
        elif kind == F.FrameKind.SYNC:
            if values is None:
                return
            cycle, period_us = values[0], values[1]
            if self.mode == "lockstep":
                if self._synced:
                    self._advance()
                self._synced = True
            drive.on_sync(now, cycle, period_us)
            self._check_travel()  # the watchdogs run after the queue is drained (run())
            self._sample(cycle)
        elif kind == F.FrameKind.FORCE_COMMAND:
            drive.on_command(now, status, values[0] if values is not None else 0.0)
            if status in _USABLE:
                self.stats.commands_ok += 1
            else:
                self.stats.commands_bad += 1
        elif kind == F.FrameKind.DRIVE_CONTROL:
            drive.on_control(now, status, values[0] if values is not None else 0)
        elif kind == F.FrameKind.HEARTBEAT and values is not None \
                and msg.arbitration_id == F.HEARTBEAT[F.Node.CONTROLLER].can_id:
            drive.on_controller_heartbeat(now, status, values[1])

    # ------------------------------------------------------------------ run

    def stop(self) -> None:
        self._stop.set()

    def run(self, duration_s: float | None = None) -> PlantStats:
        """Serve the bus until stopped, ``duration_s`` elapsed or the bus fails."""
        freeze_heap()  # no multi-ms garbage-collector pauses while serving the bus
        t_end = None if duration_s is None else time.monotonic() + duration_s
        # wake at least twice a period so the watchdog fires on time even when nothing arrives
        poll_s = min(0.002, self.period_s / 2)
        stepper = None
        if self.mode == "realtime":
            stepper = threading.Thread(target=self._realtime_steps, name="plant-model", daemon=True)
            stepper.start()
        try:
            while not self._stop.is_set():
                now = time.monotonic()
                if t_end is not None and now >= t_end:
                    break
                self._heartbeats(now)
                msg = self._receive(poll_s)
                # Handle everything queued before judging the peer: a stall of this
                # process (it is a simulation on a general-purpose OS) must not look
                # like a silent controller to the drive's watchdog.
                while msg is not None:
                    self._handle(msg, time.monotonic())
                    msg = self._receive(0.0)
                now = time.monotonic()
                self.sender.flush_delayed(now)
                self._supervise(now)  # the watchdog runs on the node's own clock, SYNC or not
        finally:
            self._stop.set()
            if stepper is not None:
                stepper.join(timeout=1.0)
        return self.stats

    def _realtime_steps(self) -> None:
        timer = PeriodicTimer(round(self.period_s * 1e9), spin_ns=0)
        timer.start()
        while not self._stop.is_set():
            timer.wait()
            self._advance()
        self.stats.steps_skipped = timer.skipped
