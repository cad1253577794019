"""The drive's state machine of PROTOCOL.md §7, as pure logic (no physics, no I/O).

A drive node (the real firmware's reference, or the simulated plant) feeds it every
decoded frame and the time on its own monotonic clock, calls :meth:`poll` regularly
(at least once per cycle), applies :attr:`DriveStateMachine.force_n` and reports
:meth:`DriveStateMachine.status_values` in DRIVE_STATUS.  EMCY frames to send collect
in :attr:`DriveStateMachine.events`.
"""

from __future__ import annotations

from ..errors import ProtocolError
from . import frames as F
from .e2e import USABLE, FrameStatus

_DISABLED, _ENABLED, _FAULT = F.DriveState.DISABLED, F.DriveState.ENABLED, F.DriveState.FAULT

#: When a usable FORCE_COMMAND acts: at once, or at the next SYNC (``drive.apply``).
APPLY_MODES = ("on_arrival", "on_sync")

_CYCLE16 = 0xFFFF  #: FORCE_COMMAND's ``cycle``: the low 16 bits of the SYNC cycle it answers

#: EMCY detail of an ENABLE_REJECTED warning.
REJECT_NOT_ARMED = 1
REJECT_IN_FAULT = 2
REJECT_NO_SYNC = 3
REJECT_VERSION = 0x100  #: + the protocol version seen


class DriveStateMachine:
    """DISABLED → ENABLED → FAULT with the arming precondition and the timeouts.

    Parameters
    ----------
    force_limit_N
        The drive's own limit F_drive (0 < F_drive ≤ ``frames.FORCE_LIMIT_N``); valid
        commands beyond it are clamped and reported as ``limited``.
    apply
        When a usable FORCE_COMMAND acts (PROTOCOL.md §7, ``drive.apply``): ``on_arrival``
        at once; ``on_sync`` the latest one received that answers the latest SYNC (its
        ``cycle`` is that SYNC's) is applied at the next SYNC (a fixed one-period delay
        from the sample, as a synchronous CANopen RPDO); one answering an earlier SYNC
        (late) is counted in :attr:`stale_commands` and never applied: the force holds, as
        for a missing command.
    """

    def __init__(self, force_limit_N: float = F.FORCE_LIMIT_N, apply: str = "on_arrival") -> None:
        if not 0.0 < force_limit_N <= F.FORCE_LIMIT_N:
            raise ProtocolError(f"force_limit_N: must be in (0, {F.FORCE_LIMIT_N:g}] N, got {force_limit_N!r}")
        if apply not in APPLY_MODES:
            raise ProtocolError(f"apply: must be one of {', '.join(APPLY_MODES)}, got {apply!r}")
        self.force_limit_N = force_limit_N
        self.apply = apply
        self._on_sync = apply == "on_sync"
        self._pending: float | None = None  #: on_sync: the latest usable command, for the next SYNC
        self.applied_at_sync = False  #: on_sync: the last SYNC applied a pending command
        #: on_sync: usable commands not applied because they answered an earlier SYNC (late)
        self.stale_commands = 0
        self.state = _DISABLED
        self.fault = F.FaultCode.NONE
        self.force_n = 0.0  #: force to apply now
        self.limited = False
        self.cycle = 0  #: last SYNC cycle
        #: EMCY frames to send: (fault, severity, detail, cycle); the caller drains it.
        self.events: list[tuple[F.FaultCode, F.Severity, int, int]] = []
        self._period_s: float | None = None
        self._last_sync_s: float | None = None
        self._last_command_s: float | None = None
        self._last_heartbeat_s: float | None = None
        self._last_estop_s: float | None = None
        self._heartbeat_version = F.PROTOCOL_VERSION
        self._arm_count = 0
        self._zero_command_this_cycle = False

    # -- reports -------------------------------------------------------------------

    @property
    def armed(self) -> bool:
        return self.state is _DISABLED and self._arm_count >= F.ARM_CYCLES

    def status_values(self) -> tuple[F.DriveState, F.FaultCode, float, bool, bool]:
        """Arguments for ``Encoder.encode_drive_status(state, fault, force, limited=, armed=)``."""
        return self.state, self.fault, self.force_n, self.limited, self.armed

    # -- inputs --------------------------------------------------------------------

    def on_sync(self, now_s: float, cycle: int, period_us: int) -> None:
        """A usable SYNC: starts a cycle; a cycle without an OK zero command disarms."""
        if self._last_sync_s is not None and not self._zero_command_this_cycle:
            self._arm_count = 0
        self.applied_at_sync = False
        if self._pending is not None:  # on_sync: the command received since the last SYNC acts now
            self._set_force(self._pending)
            self._pending = None
            self.applied_at_sync = True
        self._zero_command_this_cycle = False
        self._last_sync_s = now_s
        self._period_s = period_us * 1e-6
        self.cycle = cycle

    def on_command(self, now_s: float, status: FrameStatus, force_n: float, cycle: int | None = None) -> None:
        """A FORCE_COMMAND with its receiver status (values ignored unless usable) and its
        ``cycle`` (the low 16 bits of the SYNC it answers; None: not judged)."""
        if self.state is _FAULT:
            return
        if status is FrameStatus.OUT_OF_RANGE:
            if self.state is _ENABLED:
                self._enter_fault(F.FaultCode.COMMAND_OUT_OF_RANGE)
            self._arm_count = 0
            return
        if status not in USABLE:  # never feeds the watchdog
            if self.state is _DISABLED:
                self._arm_count = 0
            return
        if self.state is _DISABLED:
            if status is FrameStatus.OK and force_n == 0.0 and not self._zero_command_this_cycle:
                self._arm_count += 1
                self._zero_command_this_cycle = True
            elif status is not FrameStatus.OK or force_n != 0.0:
                self._arm_count = 0
            return
        self._last_command_s = now_s  # the watchdog is fed by a late command too (§7)
        if not self._on_sync:
            self._set_force(force_n)
        elif cycle is not None and cycle != self.cycle & _CYCLE16:
            self.stale_commands += 1  # late: applied at the next SYNC it would act a cycle late
        else:
            self._pending = force_n  # the latest usable one wins

    def _set_force(self, force_n: float) -> None:
        limit = self.force_limit_N
        self.limited = not -limit <= force_n <= limit
        self.force_n = max(-limit, min(limit, force_n))

    def on_control(self, now_s: float, status: FrameStatus, request: int) -> None:
        """A DRIVE_CONTROL request; only usable frames count."""
        if status not in USABLE:
            return
        if request == F.DriveRequest.ENABLE:
            self._enable(now_s)
        elif request == F.DriveRequest.DISABLE:
            if self.state is _ENABLED:
                self.state = _DISABLED
                self._zero_output()
                self._arm_count = 0
        elif request == F.DriveRequest.CLEAR_FAULT:
            if self.state is _FAULT and self._cause_gone(now_s):
                self.events.append((self.fault, F.Severity.CLEARED, 0, self.cycle))
                self.state = _DISABLED
                self.fault = F.FaultCode.NONE
                self._arm_count = 0

    def on_estop(self, now_s: float) -> None:
        """Any frame on the ESTOP ID, whatever its status."""
        self._last_estop_s = now_s
        if self.state is not _FAULT:
            self._enter_fault(F.FaultCode.EMERGENCY_STOP)

    def on_controller_heartbeat(self, now_s: float, status: FrameStatus, protocol_version: int) -> None:
        """The controller's heartbeat; supervision starts with the first one."""
        if status in USABLE:
            self._last_heartbeat_s = now_s
            self._heartbeat_version = protocol_version

    def raise_fault(self, fault: F.FaultCode, detail: int = 0) -> None:
        """A local fault (over-current, travel limit …); the caller re-raises it while it persists."""
        if self.state is not _FAULT:
            self._enter_fault(fault, detail)

    def poll(self, now_s: float) -> None:
        """Check the timeouts; call at least once per cycle, also when nothing arrives."""
        period = self._period_s
        if period is None:
            return
        timeout = F.timeout_s(F.COMMAND_TIMEOUT_CYCLES, period)
        sync_stale = self._last_sync_s is None or now_s - self._last_sync_s > timeout
        heartbeat_lost = (self._last_heartbeat_s is not None
                          and now_s - self._last_heartbeat_s > F.HEARTBEAT_TIMEOUT_S)
        if self.state is _DISABLED and (sync_stale or heartbeat_lost):
            self._arm_count = 0
        if self.state is not _ENABLED:
            return
        if self._last_command_s is None or now_s - self._last_command_s > timeout:
            self._enter_fault(F.FaultCode.COMMAND_TIMEOUT)
        elif sync_stale:
            self._enter_fault(F.FaultCode.SYNC_TIMEOUT)
        elif heartbeat_lost:
            self._enter_fault(F.FaultCode.HEARTBEAT_LOST)

    # -- transitions ------------------------------------------------------------------

    def _enable(self, now_s: float) -> None:
        if self.state is _ENABLED:
            return
        if self.state is _FAULT:
            reason = REJECT_IN_FAULT
        elif self._last_sync_s is None:
            reason = REJECT_NO_SYNC
        elif self._heartbeat_version != F.PROTOCOL_VERSION:
            reason = REJECT_VERSION + self._heartbeat_version
        elif not self.armed:
            reason = REJECT_NOT_ARMED
        else:
            self.state = _ENABLED
            self._last_command_s = now_s  # the watchdog starts now
            self._zero_output()
            return
        self.events.append((F.FaultCode.ENABLE_REJECTED, F.Severity.WARNING, reason, self.cycle))

    def _enter_fault(self, fault: F.FaultCode, detail: int = 0) -> None:
        self.state = _FAULT
        self.fault = fault
        self._zero_output()
        self._arm_count = 0
        self.events.append((fault, F.Severity.FAULT, detail, self.cycle))

    def _zero_output(self) -> None:
        self.force_n = 0.0
        self.limited = False
        self._pending = None  # a command waiting for its SYNC never acts after a stop

    def _cause_gone(self, now_s: float) -> bool:
        """An e-stop still being repeated blocks clearing any fault; local faults are re-raised by the caller."""
        return self._last_estop_s is None or now_s - self._last_estop_s >= F.ESTOP_CLEAR_S
