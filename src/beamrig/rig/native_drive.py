"""beamrig's own stage drive in the simulated plant (``rig.drive: beamrig``).

The reference state machine (:class:`beamrig.protocol.drive.DriveStateMachine`) on the
node's frames and clock: FORCE_COMMAND, DRIVE_CONTROL, ESTOP and the controller's heartbeat
go in; BASE_ENCODER and DRIVE_STATUS answer each SYNC; its EMCY frames go out at each
:meth:`NativePlantDrive.flush`; it heartbeats as node DRIVE.  In lockstep mode the model
steps at each SYNC (the period it carries) before the sample, with the force of the
previous cycle.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..protocol import frames as F
from ..protocol.codec import Encoder
from ..protocol.drive import DriveStateMachine
from ..protocol.e2e import USABLE, FrameStatus
from .events import EventName
from .plant_drive import PlantHost

__all__ = ["NativePlantDrive"]

_ESTOP, _COMMAND, _CONTROL, _HEARTBEAT = (F.FrameKind.ESTOP, F.FrameKind.FORCE_COMMAND,
                                          F.FrameKind.DRIVE_CONTROL, F.FrameKind.HEARTBEAT)
_ENABLED = F.DriveState.ENABLED
#: the sample times kept, by the command's cycle bits (FORCE_COMMAND carries 16; a reply
#: older than this many cycles is not matched); the delays kept (the latest, at 1 kHz 17 min)
_CYCLES, _CYCLE_MASK, _DELAY_RING = 256, 0xFF, 1 << 20


class NativePlantDrive:
    """The :class:`~beamrig.rig.plant_drive.PlantDrive` of beamrig's protocol.

    :attr:`machine` is the state machine itself (its ``state``, ``fault`` and ``force_n``
    are the drive's).
    """

    own_ids: frozenset[int] = frozenset()  # every frame it takes is beamrig's, decoded by the node

    def __init__(self, host: PlantHost) -> None:
        self._host = host
        self.apply = host.cfg.drive.apply
        self.machine = DriveStateMachine(apply=self.apply)
        self.encoder = Encoder(F.Node.DRIVE)
        self._synced = False  #: lockstep: a SYNC came, so the next one steps the model
        #: sample-to-application delay of each applied command [s] (host monotonic clock):
        #: the SYNC's sample time per low cycle bits, the delays in a preallocated ring
        self._sampled_s = np.full(_CYCLES, np.nan)
        self._delays_s = np.empty(_DELAY_RING)
        self._delay_count = 0
        self._pending_cycle = -1  #: on_sync: the cycle of the command waiting for its SYNC

    @property
    def state(self) -> F.DriveState:
        return self.machine.state

    @property
    def fault(self) -> F.FaultCode:
        return self.machine.fault

    @property
    def force_n(self) -> float:
        return self.machine.force_n

    def poll(self, now: float) -> None:
        self.machine.poll(now)

    def on_frame(self, kind: F.FrameKind, values: Any, status: FrameStatus, now: float) -> None:
        machine = self.machine
        if kind is _ESTOP:
            machine.on_estop(now)
        elif kind is _COMMAND:  # the state machine judges unusable commands itself (watchdog, range)
            stale = machine.stale_commands
            cycle = int(values[1]) if values is not None else None
            machine.on_command(now, status, values[0] if values is not None else 0.0, cycle)
            if machine.state is _ENABLED and status in USABLE and machine.stale_commands == stale:
                self._taken(int(values[1]))  # taken: applied now or at the next SYNC
        elif kind is _CONTROL:
            machine.on_control(now, status, values[0])
        elif kind is _HEARTBEAT:
            machine.on_controller_heartbeat(now, status, values[1])

    def on_raw(self, can_id: int, data: bytes, wall_s: float) -> None:
        raise AssertionError(f"the native drive has no frames of its own (0x{can_id:03X})")

    def on_sync(self, wall_s: float, cycle: int, period_us: int) -> bool:
        host = self._host
        now = host.drive_time(wall_s, period_us * 1e-6)
        on_clock = True
        if host.mode == "lockstep":
            on_clock = host.accepts_period(period_us)
            if on_clock:
                if self._synced:
                    host.step_model()
                self._synced = True
        self.machine.on_sync(now, cycle, period_us)
        if self.machine.applied_at_sync:
            self._record(self._pending_cycle, time.monotonic())
        self._sampled_s[cycle & _CYCLE_MASK] = time.monotonic()  # the tip sensor samples right after
        return on_clock

    def _taken(self, cycle16: int) -> None:
        """A usable command while ENABLED: its delay now (on_arrival) or at its SYNC (on_sync)."""
        if self.apply == "on_sync":
            self._pending_cycle = cycle16
        else:
            self._record(cycle16, time.monotonic())

    def _record(self, cycle16: int, applied_s: float) -> None:
        sampled = self._sampled_s[cycle16 & _CYCLE_MASK]
        if sampled == sampled:  # the sample it answers was seen here
            self._delays_s[self._delay_count % _DELAY_RING] = applied_s - sampled
            self._delay_count += 1

    def sync_reply(self, cycle: int, encoder: tuple[float, float] | None) -> None:
        send, enc = self._host.send, self.encoder
        if encoder is not None:
            send(F.BASE_ENCODER.can_id, enc.encode_base_encoder(encoder[0], encoder[1], cycle))
        state, fault, force, limited, armed = self.machine.status_values()
        send(F.DRIVE_STATUS.can_id, enc.encode_drive_status(
            state, fault, force, limited=limited, armed=armed, cycle=cycle))

    def heartbeat(self) -> None:
        self._host.send(self.encoder.heartbeat_id, self.encoder.encode_heartbeat(F.NmtState.OPERATIONAL))

    def raise_fault(self, fault: F.FaultCode, detail: int = 0) -> None:
        self.machine.raise_fault(fault, detail)
        self.machine.force_n = 0.0  # already so unless a caller changed it: a fault applies none

    def flush(self) -> None:
        machine, host = self.machine, self._host
        for fault, severity, detail, at_cycle in machine.events:
            host.event("error" if severity is F.Severity.FAULT else "info", EventName.drive_emcy(fault.name),
                       f"drive {severity.name.lower()}: {fault.name} (detail {detail}, cycle {at_cycle})")
            host.send(self.encoder.emcy_id, self.encoder.encode_emcy(fault, severity, detail, at_cycle))
        machine.events.clear()

    def disable(self) -> None:
        self.machine.on_control(time.monotonic(), FrameStatus.OK, F.DriveRequest.DISABLE)

    def summary(self) -> dict[str, Any]:
        """``drive_apply``, the sample-to-application delay's p50/p99/max [µs] (NaN: none applied)
        and ``stale_commands`` (on_sync: late commands not applied, the force held)."""
        delays = self._delays_s[:min(self._delay_count, _DELAY_RING)] * 1e6
        stale = self.machine.stale_commands
        if not delays.size:
            return {"drive_apply": self.apply, "apply_delay_p50_us": float("nan"),
                    "apply_delay_p99_us": float("nan"), "apply_delay_max_us": float("nan"), "applied_commands": 0,
                    "stale_commands": stale}
        p50, p99 = np.percentile(delays, (50, 99))
        return {"drive_apply": self.apply, "apply_delay_p50_us": float(p50), "apply_delay_p99_us": float(p99),
                "apply_delay_max_us": float(delays.max()), "applied_commands": self._delay_count,
                "stale_commands": stale}
