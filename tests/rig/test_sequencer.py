"""The phase sequencer and the intake's cycle tally on hand-made states: no bus."""

import can
import pytest

from beamrig.protocol import frames as F
from beamrig.protocol.codec import Encoder
from beamrig.rig.intake import ALL_FRAMES, BASE, DUPLICATE_WARN_CYCLES, LATE_REPLY_CYCLES, STATUS, TIP, Intake
from beamrig.rig.phase import Phase
from beamrig.rig.sequencer import STOP_CYCLES, PhaseSequencer
from beamrig.rig.supervisor import CycleState, Limits

LIMITS = Limits(sensor_timeout=20, status_timeout=20, travel_limit_m=0.01, duplicate_node_cycles=10)


class _Drive:
    ids = frozenset()
    master_ids = frozenset()
    state = None
    fault = F.FaultCode.NONE
    armed = False
    base_m = 0.0

    def __init__(self):
        self.requests = []

    def request(self, request):
        self.requests.append(request)


def _sequencer(duration_s=1.0, rate_hz=100.0):
    drive, events = _Drive(), []
    seq = PhaseSequencer(drive, lambda *e: events.append(e), rate_hz=rate_hz, duration_s=duration_s)
    return seq, drive, events


def test_arming_waits_for_fresh_samples_and_armed_then_requests_enable():
    seq, drive, _ = _sequencer()
    state = CycleState(LIMITS, drive_state=F.DriveState.DISABLED)
    assert seq.advance(Phase.ARMING, 1, state) == (Phase.ARMING, None) and drive.requests == []
    state.sampling, state.drive_armed = True, True
    assert seq.advance(Phase.ARMING, 2, state) == (Phase.ARMING, None)
    assert drive.requests == [F.DriveRequest.ENABLE]
    state.missing = 1  # a stale sample: no request this cycle
    seq.advance(Phase.ARMING, 3, state)
    assert drive.requests == [F.DriveRequest.ENABLE]


def test_enabled_starts_running_and_the_duration_counts_from_there():
    seq, _, events = _sequencer(duration_s=0.5, rate_hz=100.0)
    state = CycleState(LIMITS, drive_state=F.DriveState.ENABLED)
    assert seq.advance(Phase.ARMING, 7, state) == (Phase.RUNNING, None)
    assert seq.run_start_cycle == 7 and events[-1][1] == "ENABLED"
    assert seq.advance(Phase.RUNNING, 7 + 49, state) == (Phase.RUNNING, None)
    assert seq.advance(Phase.RUNNING, 7 + 50, state) == (Phase.STOPPING, None)
    assert events[-1][1] == "DONE"


def test_no_duration_runs_until_stopped():
    seq, _, _ = _sequencer(duration_s=None)
    state = CycleState(LIMITS, drive_state=F.DriveState.ENABLED)
    assert seq.advance(Phase.RUNNING, 10**7, state) == (Phase.RUNNING, None)


def test_enable_refused_after_the_retries_or_the_timeout():
    seq, drive, _ = _sequencer()
    state = CycleState(LIMITS, drive_state=F.DriveState.DISABLED, sampling=True, drive_armed=True)
    for cycle in range(1, F.CONTROL_RETRY_CYCLES + 1):
        assert seq.advance(Phase.ARMING, cycle, state)[1] is None
    phase, fault = seq.advance(Phase.ARMING, F.CONTROL_RETRY_CYCLES + 1, state)
    assert fault.code is F.FaultCode.ENABLE_REJECTED and "(state DISABLED)" in fault.message
    seq, _, _ = _sequencer()
    silent = CycleState(LIMITS)  # no DRIVE_STATUS ever: the message says so
    _, fault = seq.advance(Phase.ARMING, seq.enable_timeout_cycles + 1, silent)
    assert fault.code is F.FaultCode.ENABLE_REJECTED
    assert "unknown: no DRIVE_STATUS" in fault.message and "samples none" in fault.message
    assert seq.advance(Phase.ARMING, seq.enable_timeout_cycles, CycleState(LIMITS))[1] is None


def test_stopping_disables_until_confirmed_and_ends():
    seq, drive, events = _sequencer()
    state = CycleState(LIMITS, drive_state=F.DriveState.ENABLED)
    assert seq.advance(Phase.STOPPING, 1, state) == (Phase.STOPPING, None)
    assert drive.requests == [F.DriveRequest.DISABLE]
    state.drive_state = F.DriveState.DISABLED
    phases = [seq.advance(Phase.STOPPING, c, state)[0] for c in range(2, 5)]
    assert phases == [Phase.STOPPING, Phase.DONE, Phase.DONE]  # two more zero-force cycles


def test_a_disable_never_confirmed_is_reported_once_and_the_stop_ends():
    seq, drive, events = _sequencer()
    state = CycleState(LIMITS, drive_state=F.DriveState.ENABLED)
    phases = [seq.advance(Phase.STOPPING, c, state)[0] for c in range(1, STOP_CYCLES + 1)]
    assert phases[-1] is Phase.DONE and Phase.DONE not in phases[:-1]
    assert drive.requests == [F.DriveRequest.DISABLE] * F.CONTROL_RETRY_CYCLES
    assert [e[1] for e in events] == ["DISABLE_UNCONFIRMED"]


@pytest.mark.parametrize("rate_hz, requests", [(50.0, 10), (500.0, 10), (1000.0, 20), (5000.0, 100)])
def test_estop_waits_max_10_disable_requests_or_20_ms(rate_hz, requests):
    """At 5 kHz 10 cycles are 2 ms, less than a drive's reaction: 20 ms of requests first."""
    seq, drive, events = _sequencer(rate_hz=rate_hz)
    state = CycleState(LIMITS, drive_state=F.DriveState.ENABLED)
    assert seq.disable_confirm_cycles == requests and seq.stop_cycles == requests + 10
    phases = [seq.advance(Phase.STOPPING, c, state)[0] for c in range(1, seq.stop_cycles + 1)]
    assert phases[-1] is Phase.DONE and Phase.DONE not in phases[:-1]
    assert drive.requests == [F.DriveRequest.DISABLE] * requests
    assert [e[1] for e in events] == ["DISABLE_UNCONFIRMED"]
    assert f"after {requests} DISABLE requests (one a cycle, {requests / rate_hz * 1e3:.3g} ms)" in events[0][2]


def _intake():
    class Node:
        rx_failing = 0

        def __init__(self):
            self.events = []

        def event(self, *e):
            self.events.append(e)

    node, state = Node(), CycleState(LIMITS)
    from beamrig.rig.masters import OwnFrames

    return Intake(node, lambda timeout: None, state, _Drive(), OwnFrames({F.SYNC.can_id}), collect_ns=0,
                  lockstep=False, busy_poll=False), node, state


def _close(intake, got):
    """Cycle ``intake.cycle + 1`` with this cycle's replies of the ``got`` bits dispatched."""
    intake.cycle += 1
    frames = {TIP: F.TIP_SENSOR, BASE: F.BASE_ENCODER, STATUS: F.DRIVE_STATUS}
    assert sum(_reply(intake, frame, intake.cycle) for bit, frame in frames.items() if got & bit) == got
    intake.close_cycle(got)


def test_the_cycle_tally_counts_missing_samples_lost_frames_and_status_age():
    intake, _, state = _intake()
    _close(intake, ALL_FRAMES)
    assert state.sampling and state.missing == 0 and state.status_age == 0
    _close(intake, TIP | STATUS)
    assert state.missing == 1 and state.status_age == 0
    _close(intake, BASE)
    assert state.missing == 1 and state.status_age == 1  # the newest tip sample is one cycle old
    assert intake.counters.sensor_misses == 2 and intake.counters.frames_lost == 3
    _close(intake, TIP | BASE)
    assert state.missing == 0 and state.status_age == 2


def _message(frame, answers, w0_m=0.001):
    """A usable reply of ``frame`` to SYNC ``answers``, as the plant encodes it."""
    encoder = Encoder(F.Node.TIP_SENSOR if frame is F.TIP_SENSOR else F.Node.DRIVE)
    data = {F.TIP_SENSOR: lambda: encoder.encode_tip_sensor(w0_m, 0.0, answers),
            F.BASE_ENCODER: lambda: encoder.encode_base_encoder(0.0, 0.0, answers),
            F.DRIVE_STATUS: lambda: encoder.encode_drive_status(F.DriveState.ENABLED, F.FaultCode.NONE, 0.0,
                                                                armed=True, cycle=answers)}[frame]()
    return can.Message(arbitration_id=frame.can_id, data=data, is_extended_id=False)


def _reply(intake, frame, answers):
    return intake.dispatch(_message(frame, answers))


def test_a_late_reply_counts_its_own_age_not_a_missing_sample():
    """PROTOCOL.md §8: the timeouts count cycles without a usable reply. A reply to the SYNC
    before (a plant slowed by its host) is one: the sample is one cycle old, not missing."""
    intake, _, state = _intake()
    frames = (F.TIP_SENSOR, F.BASE_ENCODER, F.DRIVE_STATUS)
    intake.cycle = 1
    assert [_reply(intake, f, 1) for f in frames] == [TIP, BASE, STATUS]
    intake.close_cycle(ALL_FRAMES)
    for cycle in range(2, 60):  # every reply comes during the next cycle
        intake.cycle = cycle
        assert [_reply(intake, f, cycle - 1) for f in frames] == [0, 0, 0]  # not this cycle's
        intake.close_cycle(0)
        assert state.missing == 1 and state.status_age == 1
    assert intake.counters.sensor_misses == 58 and not state.timed_out


def test_a_reply_older_than_the_late_bound_does_not_refresh_the_sample():
    intake, _, state = _intake()
    intake.cycle = 1
    _reply(intake, F.TIP_SENSOR, 1), _reply(intake, F.BASE_ENCODER, 1)
    intake.close_cycle(TIP | BASE)
    stale = LATE_REPLY_CYCLES + 1
    for cycle in range(2, 2 + 25):
        intake.cycle = cycle
        if cycle > stale:
            _reply(intake, F.TIP_SENSOR, cycle - stale), _reply(intake, F.BASE_ENCODER, cycle - stale)
        intake.close_cycle(0)
    assert state.missing == 25 and state.timed_out  # only the sample of cycle 1 counted


def test_repeated_frames_in_a_row_are_counted_and_warned_once():
    intake, node, state = _intake()
    for _ in range(DUPLICATE_WARN_CYCLES + 2):
        intake._repeats = 1  # as _repeated leaves it for a cycle with a repeated frame
        intake.close_cycle(ALL_FRAMES)
    assert state.duplicate_cycles == DUPLICATE_WARN_CYCLES + 2
    assert [e[1] for e in node.events] == ["DUPLICATE_FRAMES"]
    intake.close_cycle(ALL_FRAMES)  # a clean cycle ends the run of repeats
    assert state.duplicate_cycles == 0


def test_enable_waits_for_rig_arming_s_of_samples():
    drive = _Drive()
    seq = PhaseSequencer(drive, lambda *e: None, rate_hz=1000.0, duration_s=1.0, arming_s=0.2)
    assert seq.arming_samples == 200 and seq.enable_timeout_cycles == 1000
    state = CycleState(LIMITS, drive_state=F.DriveState.DISABLED, sampling=True, drive_armed=True,
                       arming_samples=199)
    seq.advance(Phase.ARMING, 199, state)
    assert drive.requests == []
    state.arming_samples = 200
    seq.advance(Phase.ARMING, 200, state)
    assert drive.requests == [F.DriveRequest.ENABLE]
    short = PhaseSequencer(drive, lambda *e: None, rate_hz=1000.0, duration_s=0.1, arming_s=0.2)
    assert short.enable_timeout_cycles == 200 + 3 * F.ARM_CYCLES  # the arming fits in the enable timeout


def test_a_reply_that_may_be_sixteen_syncs_old_is_not_credited_as_late():
    """The alive counter counts modulo 16: a reply read as one SYNC late may be 17 late, one
    read as on time 16 late. When the older reading is still newer than the values held (the
    sender skipped 15 SYNCs or more), it is held as the older one and credited nothing: such
    a gap ends in the sensor timeout."""
    intake, _, state = _intake()
    intake.cycle = 1
    _reply(intake, F.TIP_SENSOR, 1), _reply(intake, F.BASE_ENCODER, 1)
    intake.close_cycle(TIP | BASE)
    for cycle in range(2, 20):  # silent
        intake.cycle = cycle
        intake.close_cycle(0)
    intake.cycle = 20
    _reply(intake, F.TIP_SENSOR, 3), _reply(intake, F.BASE_ENCODER, 3)  # reads as 19: or 3?
    intake.close_cycle(0)
    assert state.missing == 19  # not credited
    intake.cycle = 21
    assert [_reply(intake, F.TIP_SENSOR, 21), _reply(intake, F.BASE_ENCODER, 21)] == [0, 0]  # or 5?
    intake.close_cycle(0)
    assert state.missing == 20 and state.timed_out


def test_the_late_replies_after_a_plant_stall_are_credited():
    """A plant stalled 16 ms answers the queued SYNCs in a burst, oldest first: the held sample
    (SYNC k−16) fixes each reply's reading, so the newest ones are credited as late ones (the
    bench's udp runs ended SENSOR_TIMEOUT when they were not)."""
    intake, _, state = _intake()
    intake.cycle = 10
    _reply(intake, F.TIP_SENSOR, 10), _reply(intake, F.BASE_ENCODER, 10)
    intake.close_cycle(TIP | BASE)
    for cycle in range(11, 27):  # the plant stalls: SYNC 11..26 unanswered
        intake.cycle = cycle
        intake.close_cycle(0)
    intake.cycle = 27
    for answers in range(11, 27):  # the burst, in the cycle after SYNC 26; SYNC 11's reads as 27's
        assert _reply(intake, F.TIP_SENSOR, answers) == _reply(intake, F.BASE_ENCODER, answers) == 0
    intake.close_cycle(0)
    assert state.missing == 1 and not state.timed_out


def test_a_drained_reply_is_late_against_the_cycle_it_is_counted_in():
    """drain() runs before the next SYNC, k+1: a reply drained then is one SYNC later against
    the cycle the tally closes than against the last SYNC sent, k."""
    intake, _, state = _intake()
    intake.cycle = 1
    _reply(intake, F.TIP_SENSOR, 1), _reply(intake, F.BASE_ENCODER, 1)
    intake.close_cycle(TIP | BASE)
    for cycle in range(2, 11):
        intake.cycle = cycle
        intake.close_cycle(0)
    queue: list = []
    intake._receive = lambda timeout: queue.pop(0) if queue else None
    too_old = 10 - LATE_REPLY_CYCLES  # LATE_REPLY_CYCLES before SYNC 10, the last sent: one more before 11
    queue += [_message(F.TIP_SENSOR, too_old), _message(F.BASE_ENCODER, too_old)]
    intake.drain()
    intake.cycle = 11
    intake.close_cycle(0)
    assert state.missing == 10  # still the sample of cycle 1
    oldest = 12 - LATE_REPLY_CYCLES  # drained before SYNC 12: LATE_REPLY_CYCLES before it
    queue += [_message(F.TIP_SENSOR, oldest), _message(F.BASE_ENCODER, oldest)]
    intake.drain()
    intake.cycle = 12
    intake.close_cycle(0)
    assert state.missing == LATE_REPLY_CYCLES


def test_a_reply_older_than_the_one_held_does_not_replace_its_values():
    """Frames reordered on the way (a delayed one behind a newer one): the newer sample stays."""
    intake, _, state = _intake()
    intake.cycle = 5
    _reply(intake, F.TIP_SENSOR, 5)
    held = state.w0_m
    assert intake.dispatch(_message(F.TIP_SENSOR, 4, w0_m=0.004)) == 0
    assert state.w0_m == held == 0.001 and intake.counters.frames_ok == 2
