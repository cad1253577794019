"""Issue 22: the first day on the bench, against the simulated plant (lockstep pairs).

A position reference (an encoder that does not read 0 at the stage's rest), the start
window, the speed limit, ESTOP for a drive that will not disable, and when the drive
applies the command (``drive.apply``).
"""

from __future__ import annotations

import pytest

from beamrig.log.reader import read_log
from beamrig.protocol import frames as F
from beamrig.protocol.drive import DriveStateMachine
from beamrig.replay import replay
from beamrig.rig.controller import open_controller_log
from beamrig.rig.loop_config import rig_config
from tests.rig.live import rig_cfg, run_pair, unique_bus

OFFSET = "plant={encoder_offset_m: 0.03}"  # the stage powers up 30 mm off encoder zero


@pytest.fixture(scope="module")
def settled_pairs():
    """The paper's observer run to settling (10 s at 50 Hz), without and with the offset."""
    runs = {}
    for name, sets in (("plain", []), ("offset", [OFFSET])):
        summary, node, plant = run_pair(rig_cfg(*sets), duration_s=10.0)
        runs[name] = summary, node, plant.summary()
    return runs


@pytest.mark.long  # two 10 s runs to settling: ≈ 21 s here
def test_an_encoder_offset_is_the_reference_and_the_run_settles_as_without_it(settled_pairs):
    (plain, _, plain_plant), (offset, node, offset_plant) = settled_pairs["plain"], settled_pairs["offset"]
    assert plain["fault"] is None and offset["fault"] is None, offset["fault_message"]
    assert offset["reference"] == "at_enable"
    assert offset["reference_m"] == pytest.approx(plain["reference_m"] + 0.03, abs=1e-9)
    assert plain_plant["settling_time_s"] is not None
    assert offset_plant["settling_time_s"] == pytest.approx(plain_plant["settling_time_s"], rel=0.01)
    reference = [e for e in node.events if e.name == "REFERENCE"]
    assert reference and f"W_ref = {offset['reference_m']:+.6f} m" in reference[0].message


def test_without_the_reference_the_offset_is_a_refused_enable():
    """rig.reference absolute, a 20 mm travel limit: the encoder's 30 mm is beyond it before ENABLE."""
    summary, node, plant = run_pair(rig_cfg(OFFSET, "rig.reference=absolute", "rig.travel_limit=0.02"),
                                    duration_s=2.0)
    assert summary["fault"] == "TRAVEL_LIMIT" and summary["running_cycles"] == 0
    assert "+0.030000 m from W_ref +0.000000 m (rig.reference: absolute)" in summary["fault_message"]
    assert "travel limit 0.020000 m" in summary["fault_message"]
    assert plant.drive.state is not F.DriveState.ENABLED and plant.drive.force_n == 0.0


def test_a_stage_moving_while_arming_is_not_enabled():
    """The simulated beam swings its base 3.5 mm in the 50 Hz arming: beyond a 1 mm window."""
    summary, node, plant = run_pair(rig_cfg("rig.start_window_m=0.001"), duration_s=2.0)
    assert summary["fault"] == "ENABLE_REJECTED" and summary["running_cycles"] == 0
    assert "while arming" in summary["fault_message"] and "rig.start_window_m 1 mm" in summary["fault_message"]
    assert summary["arming_span_m"] > 0.001
    assert plant.drive.state is not F.DriveState.ENABLED


def test_the_speed_limit_stops_the_run():
    summary, node, plant = run_pair(rig_cfg("rig.speed_limit_m_per_s=0.02"), duration_s=3.0)
    assert summary["fault"] == "TRAVEL_LIMIT", summary["fault_message"]
    assert "beyond the speed limit 0.02 m/s (rig.speed_limit_m_per_s)" in summary["fault_message"]
    assert plant.drive.state is not F.DriveState.ENABLED and plant.drive.force_n == 0.0
    # the encoder's own W_t (BASE_ENCODER's base_velocity, 1 µm/s steps), not a backward
    # difference of positions (1 mm/s steps at 1 kHz, encoder noise times √2·rate)
    assert node.state.base_mps == node.state.base_mps and node.state.base_mps != 0.0


def test_a_run_with_an_offset_replays_exactly(tmp_path):
    """The log keeps W_ref per step (reference_m); replay takes W − W_ref as the loop did."""
    cfg = rig_config(rig_cfg(OFFSET))
    path = tmp_path / "offset.mcap"
    with open_controller_log(path, cfg, "virtual") as log:
        summary, node, plant = run_pair(cfg, duration_s=1.0, log=log)
    contents = read_log(path)
    steps = contents.steps.data
    assert steps["reference_m"][-1] == summary["reference_m"] and abs(steps["base_w_m"][0] - 0.03) < 1e-3
    assert float(contents.metadata["beamrig.reference"]["reference_m"]) == summary["reference_m"]
    result = replay(contents)
    assert result.max_abs_command_diff == 0.0 and result.consistent, result.mismatches


def test_a_drive_that_will_not_disable_gets_an_estop(monkeypatch):
    """DISABLE ignored by the drive: after the stated DISABLE requests the controller sends
    ESTOP, the fault's event says so, and the simulated drive stops on it."""
    real = DriveStateMachine.on_control

    def stuck(self, now_s, status, request):
        if request != F.DriveRequest.DISABLE:
            real(self, now_s, status, request)

    monkeypatch.setattr(DriveStateMachine, "on_control", stuck)
    summary, node, plant = run_pair(rig_cfg(), duration_s=0.5)
    assert summary["fault"] == "DRIVE_FAULT", summary["fault_message"]
    assert "still ENABLED after 10 DISABLE requests" in summary["fault_message"]
    assert summary["fault_message"].endswith("ESTOP sent") and summary["estop_sent"] >= 1
    assert any(e.name == "DISABLE_UNCONFIRMED" and "ESTOP sent" in e.message for e in node.events)
    assert plant.drive.state is F.DriveState.FAULT and plant.drive.fault is F.FaultCode.EMERGENCY_STOP
    assert plant.drive.force_n == 0.0


def test_a_drive_that_disables_gets_no_estop():
    summary, node, plant = run_pair(rig_cfg(), duration_s=0.5)
    assert summary["fault"] is None and summary["estop_sent"] == 0
    assert plant.drive.state is F.DriveState.DISABLED


@pytest.mark.parametrize("apply", ["on_arrival", "on_sync"])
def test_the_drive_applies_the_command_when_configured(apply):
    """on_sync: every command acts one SYNC period after its sample (50 Hz: 20 ms); on_arrival:
    as soon as it comes (well inside the period in lockstep on one host)."""
    summary, node, plant = run_pair(rig_cfg(f"drive.apply={apply}"), duration_s=1.0)
    s = plant.summary()
    assert summary["fault"] is None and s["drive_apply"] == apply and s["applied_commands"] > 30
    if apply == "on_sync":
        assert s["apply_delay_p50_us"] == pytest.approx(20_000, rel=0.25)
    else:
        assert s["apply_delay_p50_us"] < 10_000
    assert s["stale_commands"] == 0  # lockstep: every command answers the SYNC before it


@pytest.mark.parametrize("apply", ["on_arrival", "on_sync"])
def test_on_sync_never_applies_a_command_that_answers_an_earlier_sync(apply):
    """Every 10th command of the run goes out a cycle late, after the next SYNC (just before
    that cycle's own): on_sync counts it and holds the force; on_arrival has no SYNC to judge
    it by and applies it."""
    late: list[int] = []

    def during(node, plant):
        send = node.drive.command
        held: list[tuple[float, int]] = []

        def command(force_n: float, cycle: int) -> None:
            while held:
                send(*held.pop())
            if node.status.phase.name == "RUNNING" and cycle % 10 == 0:
                late.append(cycle)
                held.append((force_n, cycle))
                return
            send(force_n, cycle)

        node.drive.command = command

    summary, node, plant = run_pair(rig_cfg(f"drive.apply={apply}"), duration_s=1.0, during=during)
    s = plant.summary()
    assert summary["fault"] is None, summary["fault_message"]
    if apply == "on_sync":
        assert len(late) >= 4 and len(late) - 1 <= s["stale_commands"] <= len(late)
    else:
        assert s["stale_commands"] == 0


def test_a_reference_beyond_its_bound_is_a_refused_enable():
    """rig.reference_limit_m bounds W_ref itself: a stage resting 30 mm off encoder zero with
    a 20 mm bound is not enabled, and the message names both numbers."""
    summary, node, plant = run_pair(rig_cfg(OFFSET, "rig.reference_limit_m=0.02"), duration_s=2.0)
    assert summary["fault"] == "ENABLE_REJECTED" and summary["running_cycles"] == 0, summary["fault_message"]
    assert "W_ref +0.030000 m" in summary["fault_message"]
    assert "rig.reference_limit_m 0.020000 m" in summary["fault_message"]
    assert plant.drive.state is not F.DriveState.ENABLED and plant.drive.force_n == 0.0


def test_the_reference_bound_defaults_to_the_travel_limit():
    summary, node, plant = run_pair(rig_cfg(OFFSET, "rig.travel_limit=0.025"), duration_s=2.0)
    assert summary["fault"] == "ENABLE_REJECTED", summary["fault_message"]
    assert "rig.reference_limit_m 0.025000 m (unset: the travel limit)" in summary["fault_message"]
    summary, node, plant = run_pair(rig_cfg(OFFSET, "rig.travel_limit=0.025", "rig.reference_limit_m=0.04"),
                                    duration_s=0.5)
    assert summary["fault"] is None and summary["running_cycles"] > 0, summary["fault_message"]


def test_the_start_window_is_judged_over_rig_arming_s_at_any_rate():
    """At 1 kHz the drive's arming cycles are 12 ms: the deflected beam's slow push on the
    unheld stage (2.6 mm in 0.2 s) moved it 1 µm in them and passed a 1 mm window."""
    fast = ("rig.rate_hz=1000", "rig.start_window_m=0.001")
    summary, node, plant = run_pair(rig_cfg(*fast, "rig.arming_s=0"), duration_s=0.3)
    assert summary["fault"] is None and summary["arming_span_m"] < 1e-4  # what the 12 cycles saw
    summary, node, plant = run_pair(rig_cfg(*fast), duration_s=0.3)  # rig.arming_s: 0.2 s by default
    assert summary["fault"] == "ENABLE_REJECTED" and summary["running_cycles"] == 0, summary["fault_message"]
    assert summary["arming_span_m"] > 0.001 and "rig.start_window_m 1 mm" in summary["fault_message"]
    summary, node, plant = run_pair(rig_cfg("rig.rate_hz=1000"), duration_s=0.3)
    assert summary["fault"] is None and node.state.arming_samples >= 200
    assert node.sequencer.run_start_cycle > 200  # ENABLE only after 0.2 s of samples


@pytest.mark.parametrize("drive, said, unsaid", [
    ("beamrig", "drive.apply on_sync", "CiA 402"),
    ("cia402", "commands applied synchronous (CiA 402: RPDO1 acts at the next SYNC", "drive.apply on_sync;")])
def test_the_start_report_gives_drive_apply_for_the_native_drive_only(drive, said, unsaid):
    """drive.apply is the native drive's: a CiA 402 drive's RPDO is synchronous whatever it says."""
    from beamrig.rig.session import PlantThread, run_controller

    cfg = rig_cfg(f"rig.drive={drive}", "drive.apply=on_sync")
    bus, lines = unique_bus(), []
    with PlantThread(cfg, bus, mode="lockstep"):
        result = run_controller(cfg, bus, duration=0.2, announce=lines.append)
    assert result.run.fault is None, result.run.fault_message
    report = "\n".join(lines)
    assert said in report and unsaid not in report, report
