"""The drive state machine behaves as PROTOCOL.md section 7 says, number for number."""

from __future__ import annotations

import pytest

from beamrig.errors import ProtocolError
from beamrig.protocol import drive as D
from beamrig.protocol import frames as F
from beamrig.protocol.drive import DriveStateMachine
from beamrig.protocol.e2e import FrameStatus

T = 10e-3  # 100 Hz: 3 T = 30 ms is above TIMEOUT_FLOOR_S, so the cycle counts govern
OK, SEQ, REP, CRC, RANGE = (FrameStatus.OK, FrameStatus.WRONG_SEQUENCE, FrameStatus.REPEATED,
                            FrameStatus.WRONG_CRC, FrameStatus.OUT_OF_RANGE)


class Rig:
    """Drives the state machine cycle by cycle on a clock of period T."""

    def __init__(self, limit: float = 100.0) -> None:
        self.drive = DriveStateMachine(limit)
        self.k = 0

    @property
    def now(self) -> float:
        return self.k * T

    def cycle(self, force: float | None = 0.0, status: FrameStatus = OK, *, sync: bool = True) -> None:
        if sync:
            self.drive.on_sync(self.now, self.k, round(T * 1e6))
        if force is not None:
            self.drive.on_command(self.now + 0.7 * T, status, force)
        self.k += 1
        self.drive.poll(self.now)

    def control(self, request: F.DriveRequest, status: FrameStatus = OK) -> None:
        self.drive.on_control(self.now - 0.2 * T, status, request)

    def enabled_rig(self) -> "Rig":
        for _ in range(F.ARM_CYCLES):
            self.cycle(0.0)
        self.control(F.DriveRequest.ENABLE)
        assert self.drive.state is F.DriveState.ENABLED
        return self


def _enabled() -> Rig:
    return Rig().enabled_rig()


def test_power_up_is_disabled_with_zero_force():
    drive = DriveStateMachine()
    assert drive.status_values() == (F.DriveState.DISABLED, F.FaultCode.NONE, 0.0, False, False)


def test_enable_needs_arm_cycles_of_ok_zero_commands():
    rig = Rig()
    for _ in range(F.ARM_CYCLES - 1):
        rig.cycle(0.0)
    assert not rig.drive.armed
    rig.control(F.DriveRequest.ENABLE)
    assert rig.drive.state is F.DriveState.DISABLED
    assert rig.drive.events[-1] == (F.FaultCode.ENABLE_REJECTED, F.Severity.WARNING, D.REJECT_NOT_ARMED, rig.k - 1)
    rig.cycle(0.0)
    assert rig.drive.armed
    rig.control(F.DriveRequest.ENABLE)
    assert rig.drive.state is F.DriveState.ENABLED


@pytest.mark.parametrize("spoiler", [
    dict(force=0.5), dict(force=0.0, status=SEQ), dict(force=0.0, status=REP),
    dict(force=0.0, status=CRC), dict(force=None)])
def test_anything_but_an_ok_zero_command_resets_arming(spoiler):
    rig = Rig()
    for _ in range(F.ARM_CYCLES - 1):
        rig.cycle(0.0)
    rig.cycle(**spoiler)
    rig.cycle(0.0)
    assert not rig.drive.armed


def test_nonzero_command_while_disabled_is_never_applied():
    rig = Rig()
    rig.cycle(5.0)
    assert rig.drive.force_n == 0.0


def test_enabled_applies_and_clamps_commands():
    rig = _enabled()
    rig.cycle(42.0)
    assert (rig.drive.force_n, rig.drive.limited) == (42.0, False)
    rig.cycle(-250.0, SEQ)
    assert (rig.drive.force_n, rig.drive.limited) == (-100.0, True)


def test_command_timeout_after_three_cycles_without_a_usable_command():
    rig = _enabled()
    rig.cycle(10.0)
    rig.cycle(None)
    rig.cycle(None)
    assert rig.drive.state is F.DriveState.ENABLED and rig.drive.force_n == 10.0  # held
    rig.cycle(None)
    rig.cycle(None)
    assert rig.drive.status_values()[:3] == (F.DriveState.FAULT, F.FaultCode.COMMAND_TIMEOUT, 0.0)
    assert rig.drive.events[-1][:2] == (F.FaultCode.COMMAND_TIMEOUT, F.Severity.FAULT)


@pytest.mark.parametrize("status", [REP, CRC, FrameStatus.WRONG_DLC])
def test_unusable_commands_do_not_feed_the_watchdog(status):
    rig = _enabled()
    rig.cycle(10.0)
    for _ in range(4):
        rig.cycle(20.0, status)
    assert rig.drive.fault is F.FaultCode.COMMAND_TIMEOUT
    assert rig.drive.force_n == 0.0


def test_out_of_range_command_faults_at_once():
    rig = _enabled()
    rig.cycle(20_000.0, RANGE)
    assert rig.drive.fault is F.FaultCode.COMMAND_OUT_OF_RANGE and rig.drive.force_n == 0.0


def test_sync_timeout_while_commands_continue():
    rig = _enabled()
    for _ in range(5):
        rig.cycle(1.0, sync=False)
    assert rig.drive.fault is F.FaultCode.SYNC_TIMEOUT


def test_controller_heartbeat_loss_faults_an_enabled_drive():
    rig = _enabled()
    last_heartbeat = rig.now
    rig.drive.on_controller_heartbeat(last_heartbeat, OK, F.PROTOCOL_VERSION)
    while rig.now < last_heartbeat + F.HEARTBEAT_TIMEOUT_S - 2 * T:
        rig.cycle(1.0)
    assert rig.drive.state is F.DriveState.ENABLED
    for _ in range(4):
        rig.cycle(1.0)
    assert rig.drive.fault is F.FaultCode.HEARTBEAT_LOST


def test_estop_faults_every_state_and_clearing_needs_quiet():
    for rig in (Rig(), _enabled()):
        rig.drive.on_estop(rig.now)
        assert rig.drive.status_values()[:3] == (F.DriveState.FAULT, F.FaultCode.EMERGENCY_STOP, 0.0)
        for _ in range(50):  # e-stop still asserted, repeated every 10 ms
            if rig.k % 10 == 0:
                rig.drive.on_estop(rig.now)
            rig.cycle(0.0)
        rig.control(F.DriveRequest.CLEAR_FAULT)
        assert rig.drive.state is F.DriveState.FAULT
        for _ in range(round(F.ESTOP_CLEAR_S / T)):
            rig.cycle(0.0)
        rig.control(F.DriveRequest.CLEAR_FAULT)
        assert rig.drive.status_values()[:2] == (F.DriveState.DISABLED, F.FaultCode.NONE)
        assert rig.drive.events[-1][:2] == (F.FaultCode.EMERGENCY_STOP, F.Severity.CLEARED)


def test_fault_never_goes_straight_to_enabled():
    rig = _enabled()
    rig.drive.raise_fault(F.FaultCode.OVERCURRENT)
    rig.control(F.DriveRequest.ENABLE)
    assert rig.drive.state is F.DriveState.FAULT
    assert rig.drive.events[-1][:3] == (F.FaultCode.ENABLE_REJECTED, F.Severity.WARNING, D.REJECT_IN_FAULT)
    rig.control(F.DriveRequest.CLEAR_FAULT)
    assert rig.drive.state is F.DriveState.DISABLED and not rig.drive.armed


def test_disable_zeroes_force_and_requires_rearming():
    rig = _enabled()
    rig.cycle(30.0)
    rig.control(F.DriveRequest.DISABLE)
    assert (rig.drive.state, rig.drive.force_n) == (F.DriveState.DISABLED, 0.0)
    rig.control(F.DriveRequest.ENABLE)
    assert rig.drive.state is F.DriveState.DISABLED


def test_unusable_control_frames_are_ignored():
    rig = Rig()
    for _ in range(F.ARM_CYCLES):
        rig.cycle(0.0)
    rig.control(F.DriveRequest.ENABLE, CRC)
    rig.control(F.DriveRequest.ENABLE, REP)
    assert rig.drive.state is F.DriveState.DISABLED and rig.drive.events == []


def test_enable_rejected_without_sync_or_with_another_protocol_version():
    drive = DriveStateMachine()
    drive.on_control(0.0, OK, F.DriveRequest.ENABLE)
    assert drive.events[-1][2] == D.REJECT_NO_SYNC
    rig = Rig()
    rig.drive.on_controller_heartbeat(0.0, OK, 2)
    for _ in range(F.ARM_CYCLES):
        rig.cycle(0.0)
    rig.control(F.DriveRequest.ENABLE)
    assert rig.drive.events[-1][2] == D.REJECT_VERSION + 2


def test_force_limit_is_validated():
    with pytest.raises(ProtocolError):
        DriveStateMachine(2 * F.FORCE_LIMIT_N)


def test_timeouts_have_a_floor_at_high_rates():
    """At 1 kHz 3 T = 3 ms would trip on scheduling noise: the watchdog waits 20 ms."""
    from beamrig.protocol.drive import DriveStateMachine

    assert F.timeout_s(F.COMMAND_TIMEOUT_CYCLES, 1e-3) == F.TIMEOUT_FLOOR_S == 0.020
    assert F.timeout_s(F.COMMAND_TIMEOUT_CYCLES, 10e-3) == pytest.approx(0.030)
    drive = DriveStateMachine()
    now = 0.0
    for cycle in range(1, F.ARM_CYCLES + 2):
        now = cycle * 1e-3
        drive.on_sync(now, cycle, 1000)
        drive.on_command(now, OK, 0.0)
    drive.on_control(now, OK, F.DriveRequest.ENABLE)
    assert drive.state is F.DriveState.ENABLED
    drive.on_sync(now + 0.015, 99, 1000)
    drive.poll(now + 0.015)  # 15 ms of silence: still inside the floor
    assert drive.state is F.DriveState.ENABLED
    drive.poll(now + 0.021)
    assert drive.state is F.DriveState.FAULT and drive.fault is F.FaultCode.COMMAND_TIMEOUT


# ------------------------------------------------------------------ drive.apply (issue 22)

def test_on_arrival_applies_each_command_when_it_comes():
    rig = _enabled()
    rig.drive.on_command(rig.now + 0.3 * T, OK, 5.0)
    assert rig.drive.force_n == 5.0


def test_on_sync_applies_the_latest_command_at_the_next_sync():
    rig = Rig()
    rig.drive = DriveStateMachine(100.0, apply="on_sync")
    rig.enabled_rig()
    rig.drive.on_sync(rig.now, rig.k, round(T * 1e6))
    rig.drive.on_command(rig.now + 0.3 * T, OK, 5.0)
    rig.drive.on_command(rig.now + 0.4 * T, CRC, 9.0)  # unusable: never applied
    rig.drive.on_command(rig.now + 0.5 * T, OK, 150.0)  # the latest usable one wins, clamped
    assert rig.drive.force_n == 0.0 and not rig.drive.applied_at_sync
    rig.k += 1
    rig.drive.on_sync(rig.now, rig.k, round(T * 1e6))
    assert rig.drive.force_n == 100.0 and rig.drive.limited and rig.drive.applied_at_sync
    rig.k += 1
    rig.drive.on_sync(rig.now, rig.k, round(T * 1e6))  # no command since: the force holds
    assert rig.drive.force_n == 100.0 and not rig.drive.applied_at_sync


def test_on_sync_never_applies_a_command_after_a_disable():
    rig = Rig()
    rig.drive = DriveStateMachine(100.0, apply="on_sync")
    rig.enabled_rig()
    rig.drive.on_command(rig.now, OK, 5.0)
    rig.control(F.DriveRequest.DISABLE)
    rig.drive.on_sync(rig.now + T, rig.k, round(T * 1e6))
    assert rig.drive.state is F.DriveState.DISABLED and rig.drive.force_n == 0.0


def test_an_unknown_apply_mode_is_refused():
    with pytest.raises(ProtocolError, match="apply: must be one of on_arrival, on_sync"):
        DriveStateMachine(apply="later")


def test_on_sync_applies_only_a_command_that_answers_the_latest_sync():
    """FORCE_COMMAND's cycle names the SYNC it answers: a late one (it answers an earlier
    SYNC) would act a cycle late; it is counted and the force holds, as for a missing one."""
    rig = Rig()
    rig.drive = DriveStateMachine(100.0, apply="on_sync")
    rig.enabled_rig()
    sync = lambda: rig.drive.on_sync(rig.now, rig.k, round(T * 1e6))  # noqa: E731
    sync()
    rig.drive.on_command(rig.now + 0.3 * T, OK, 5.0, cycle=rig.k & 0xFFFF)  # answers this SYNC
    rig.k += 1
    sync()
    assert rig.drive.force_n == 5.0 and rig.drive.applied_at_sync and rig.drive.stale_commands == 0
    rig.drive.on_command(rig.now + 0.1 * T, OK, 7.0, cycle=(rig.k - 1) & 0xFFFF)  # the previous SYNC's: late
    rig.k += 1
    sync()
    assert rig.drive.force_n == 5.0 and not rig.drive.applied_at_sync and rig.drive.stale_commands == 1
    assert rig.drive.state is F.DriveState.ENABLED  # a late command still feeds the watchdog
    rig.drive.on_command(rig.now + 0.3 * T, OK, 9.0, cycle=(rig.k + 65536) & 0xFFFF)  # the counter wraps
    rig.k += 1
    sync()
    assert rig.drive.force_n == 9.0 and rig.drive.stale_commands == 1
