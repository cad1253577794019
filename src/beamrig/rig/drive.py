"""The stage drive's state machine (firmware-protocol/PROTOCOL.md), as the simulated plant runs it.

States DISABLED → ENABLED → FAULT.  Only a usable FORCE_COMMAND (CRC valid,
counter advanced) feeds the command watchdog — unlike ODrive's CANSimple, whose
watchdog any frame feeds, a telemetry poll here cannot keep the drive armed.

* ENABLE is accepted only from DISABLED after ``ARM_CYCLES`` consecutive usable
  zero-force commands (the controller proves it is alive and commanding zero);
  otherwise an EMCY warning ``ENABLE_REJECTED`` is sent and the state is kept.
* ENABLED: no usable command for ``COMMAND_TIMEOUT_CYCLES`` periods (own clock)
  → FAULT ``COMMAND_TIMEOUT``; an authentic out-of-range command → FAULT
  ``COMMAND_OUT_OF_RANGE``; |W| beyond the travel limit → FAULT ``TRAVEL_LIMIT``.
* ESTOP (any payload) → FAULT ``EMERGENCY_STOP`` from any state.
* DISABLE → DISABLED; CLEAR_FAULT in FAULT → DISABLED (after an e-stop only once
  no ESTOP frame has been seen for ``ESTOP_CLEAR_S``).
* The applied force is the last usable command in ENABLED, else exactly 0.
"""

from __future__ import annotations

from ..protocol import frames as F
from ..protocol.e2e import FrameStatus

_USABLE = (FrameStatus.OK, FrameStatus.WRONG_SEQUENCE)


class DriveLogic:
    """Pure state machine; the caller supplies the time (s, monotonic) and does the I/O.

    Parameters
    ----------
    period_s : float
        Cycle period T the timeouts are counted in.
    force_limit_n : float
        The drive's own force clamp (sets the status ``limited`` flag).
    travel_limit_m : float
        Soft travel limit on |W|.
    """

    def __init__(self, period_s: float, force_limit_n: float, travel_limit_m: float) -> None:
        self.period_s = period_s
        self.force_limit_n = force_limit_n
        self.travel_limit_m = travel_limit_m
        self.state = F.DriveState.DISABLED
        self.fault = F.FaultCode.NONE
        self.armed_count = 0
        self.command_n = 0.0
        self.limited = False
        self.last_command_s: float | None = None
        self.last_estop_s: float | None = None
        #: (fault, severity, detail) EMCY events raised since the caller last drained them
        self.events: list[tuple[F.FaultCode, F.Severity, int]] = []

    @property
    def armed(self) -> bool:
        return self.armed_count >= F.ARM_CYCLES

    @property
    def applied_force_n(self) -> float:
        return self.command_n if self.state == F.DriveState.ENABLED else 0.0

    def _raise(self, fault: F.FaultCode, detail: int = 0) -> None:
        if self.state != F.DriveState.FAULT:
            self.state = F.DriveState.FAULT
            self.fault = fault
            self.command_n = 0.0
            self.events.append((fault, F.Severity.FAULT, detail))

    def on_command(self, force_n: float | None, status: FrameStatus, now_s: float) -> None:
        """A FORCE_COMMAND frame was received and classified."""
        if status == FrameStatus.OUT_OF_RANGE:
            if self.state == F.DriveState.ENABLED:
                self._raise(F.FaultCode.COMMAND_OUT_OF_RANGE)
            self.armed_count = 0
            return
        if status not in _USABLE or force_n is None:
            return  # corrupted, repeated or malformed: does not feed the watchdog
        self.last_command_s = now_s
        self.armed_count = self.armed_count + 1 if force_n == 0.0 else 0
        if self.state == F.DriveState.ENABLED:
            self.limited = abs(force_n) > self.force_limit_n
            self.command_n = max(-self.force_limit_n, min(self.force_limit_n, force_n))

    def on_control(self, request: int, now_s: float) -> None:
        """A usable DRIVE_CONTROL request."""
        if request == F.DriveRequest.ENABLE:
            if self.state == F.DriveState.DISABLED and self.armed:
                self.state = F.DriveState.ENABLED
                self.command_n = 0.0
                self.last_command_s = now_s
            elif self.state != F.DriveState.ENABLED:
                self.events.append((F.FaultCode.ENABLE_REJECTED, F.Severity.WARNING, int(self.state)))
        elif request == F.DriveRequest.DISABLE:
            if self.state == F.DriveState.ENABLED:
                self.state = F.DriveState.DISABLED
                self.command_n = 0.0
        elif request == F.DriveRequest.CLEAR_FAULT and self.state == F.DriveState.FAULT:
            estop_recent = (self.fault == F.FaultCode.EMERGENCY_STOP and self.last_estop_s is not None
                            and now_s - self.last_estop_s < F.ESTOP_CLEAR_S)
            if not estop_recent:
                self.events.append((self.fault, F.Severity.CLEARED, 0))
                self.state = F.DriveState.DISABLED
                self.fault = F.FaultCode.NONE
                self.armed_count = 0

    def on_estop(self, now_s: float) -> None:
        self.last_estop_s = now_s
        self._raise(F.FaultCode.EMERGENCY_STOP)

    def check(self, now_s: float, base_position_m: float) -> None:
        """Watchdog and travel limit; call once per cycle (and when SYNC stops)."""
        if self.state != F.DriveState.ENABLED:
            return
        if (self.last_command_s is None
                or now_s - self.last_command_s > F.COMMAND_TIMEOUT_CYCLES * self.period_s):
            gap_us = 0xFFFF if self.last_command_s is None else (now_s - self.last_command_s) * 1e6
            self._raise(F.FaultCode.COMMAND_TIMEOUT, min(0xFFFF, round(gap_us)))  # detail: gap in µs
        elif abs(base_position_m) > self.travel_limit_m:
            self._raise(F.FaultCode.TRAVEL_LIMIT)
