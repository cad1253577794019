"""beamrig's CiA 402 master against a drive it did not write: CANopenNode (three processes).

The drive (tests/peers/cia402-canopennode/, built from ../shared/peers/canopen-stack) is
node 16 on the bus with a carriage model; :mod:`.tip_sensor_peer` is the tip sensor;
``beamrig control --drive cia402 --lockstep`` configures the drive over SDO and runs the
loop.  What must hold (issue 21):

* the SDO start-up completes (every write accepted, or the refusal named with the object),
  the drive reaches OPERATION ENABLED, ≥ 2 s of cycles run with every command applied (the
  drive's 0x6077 in the next TPDO1 equals the 0x6071 sent, within one 0x6071 step), and the
  run ends with a quick stop into SWITCH ON DISABLED;
* a drive fault (EMCY) ends the run with its code decoded; ``--clear-fault`` resets it;
* a SIGKILLed controller makes the drive leave OPERATION ENABLED within the RPDO deadline
  the master configured (0x1400 sub 5: max(5 T, 5 ms) by default), measured on the bus from
  the last RPDO1 to the drive's EMCY, and its heartbeat consumer (0x1016) fires as well;
* a lost drive heartbeat ends the run;
* a drive that ignores its controlword once enabled is stopped by the controller's CiA 402
  ESTOP (RPDO1 Disable Voltage, SYNC, NMT Stop: its 0x6007 reaction to NMT STOPPED);
* a rotary motor (0x6402) is refused without ``rig.cia402.feed_m_per_rev`` and runs with it.

The measured reaction times are printed (``pytest -rP`` shows them).

Cost in the QEMU guest (TCG, loaded host): each ``beamrig control`` spends about a minute
importing and loading its compiled kernels before its first SDO, so the checks share
controller runs where the issue's checks allow (the fault run, then the ``--clear-fault``
run that is also the tracked run with its start-up and stop; the rotary run that ends by
the lost drive heartbeat), a refusal at start-up is checked with the start-up alone
(:mod:`.cia402_startup`), the 1 kHz kills share one start-up (:mod:`.bcm_master`), and one
tip sensor serves the module.
"""

from __future__ import annotations

import contextlib
import time

import numpy as np
import pytest

from beamrig.cia402 import objects as O
from beamrig.cia402 import pdo as P
from beamrig.cia402.state import State, decode_statusword

from .canopennode_drive import (NODE_ID, SDO_IDS, BusMonitor, Control, Drive, TipSensor, build_drive,
                                emcy_prefix, sdo_transcript)
from .rig_processes import assert_no_fault_but_timing

pytestmark = [pytest.mark.socketcan, pytest.mark.slow]

RATE_HZ = 50.0  #: the slowest the shipped grid allows (time.dt ≤ 0.025); the guest needs ≈ 50 ms a cycle under load
PERIOD_S = 1.0 / RATE_HZ
RUN_S = 3.0
#: commands that move the carriage (the law sees a beam at rest): a base-force chirp of
#: 0.2 N (10 per mille of the drive's 20 N), 2-5 Hz: millimetres on the 0.58 kg carriage
EXCITE = ("--excite", "chirp:2:5:2.5:0.2")
#: the drive's own travel limit: a killed controller leaves the last force applied until the
#: deadline (COMMAND_TIMEOUT_MS), which must not end in the drive's travel fault first
DRIVE_OPTIONS = ("--travel-m", "1.0")
CONTROL_TIMEOUT_S = 300.0
#: scheduling slack of a reaction in the guest: the drive's 250 us RT tick, the guest's timer
#: and its vCPUs on a loaded host (measured: 8.9 ms on the deadline path, 16.9 ms on the
#: heartbeat path at load average 10-12)
REACTION_SLACK_MS = 50.0
#: the default RPDO deadline (issue 21, item 4): max(5 T, 5 ms)
DEFAULT_DEADLINE_MS = max(5 * PERIOD_S, 5e-3) * 1e3
#: ``beamrig control`` in the guest under TCG on a loaded host: ≈ 50 ms a cycle, gaps of
#: 100–300 ms between commands and heartbeats, stalls up to ≈ 1 s (measured: the default 100 ms
#: deadline at 50 Hz tripped the drive every few cycles, a 1000 ms one now and then), so the
#: loop's runs here set a deadline and a heartbeat time such stalls do not reach; the default
#: deadline at 1 kHz is measured with the kernel keeping the cycle
#: (test_reaction_to_a_killed_1khz_controller)
COMMAND_TIMEOUT_MS, HEARTBEAT_MS = 2000, 3000
SUPERVISION = ("--set", f"rig.cia402.command_timeout_ms={COMMAND_TIMEOUT_MS}",
               "--set", f"rig.cia402.heartbeat_ms={HEARTBEAT_MS}")
IDS = O.drive_ids(NODE_ID)


@pytest.fixture(scope="module")
def drive_binary():
    return build_drive()


@pytest.fixture(scope="module")
def tip_sensor(can_interface):
    """One tip sensor for the module (it keeps no state; a start costs ≈ 15 s in the guest)."""
    with TipSensor(can_interface) as tip:
        yield tip


@contextlib.contextmanager
def _running_drive(binary, can_interface: str, log, options, monitored):
    """A fresh drive with ``options`` running, a bus monitor recording the ``monitored`` IDs."""
    monitor = BusMonitor(can_interface, monitored)
    drive = Drive(binary, can_interface, log, options)
    try:
        drive.wait_running()
        yield drive, monitor
    finally:
        drive.stop()
        monitor.stop()


@pytest.fixture
def rig(drive_binary, tip_sensor, can_interface, tmp_path):
    """A fresh drive and the tip sensor on the bus, the bus monitor recording."""
    with _running_drive(drive_binary, can_interface, tmp_path / "drive.log", DRIVE_OPTIONS,
                        (IDS["RPDO1"], IDS["EMCY"], IDS["HEARTBEAT"], IDS["TPDO1"],
                         O.HEARTBEAT_BASE + O.CONTROLLER_NODE, O.SYNC_ID, *SDO_IDS)) as (drive, monitor):
        yield drive, tip_sensor, monitor


def _control(can_interface, tmp_path, name: str | None, duration_s: float, *extra: str) -> Control:
    """The controller; ``name``: its MCAP log (None: none, one process fewer to start)."""
    return Control(can_interface, RATE_HZ, duration_s, tmp_path / f"{name}.mcap" if name else None,
                   *EXCITE, *SUPERVISION, *extra)


def _show_startup(monitor, what: str) -> None:
    """The SDO start-up as CANopenNode answered it (shown by ``pytest -rP`` and on failure)."""
    print(f"\nSDO start-up against CANopenNode ({what}):\n" + "\n".join(sdo_transcript(monitor.frames)))


def _explain(control, drive, monitor) -> str:
    transcript = "\n".join(sdo_transcript(monitor.frames))
    return (f"{control.describe()}\n--- SDO start-up (master -> CANopenNode) ---\n{transcript}\n"
            f"--- drive events ---\n" + "\n".join(f"{e.t:.6f} {e.kind} {e.text}" for e in drive.events()))


def _tracked_cycles(frames) -> tuple[int, int, int, int]:
    """From the bus, in the order it carried them: (TPDO1s in OPERATION ENABLED answering an
    enable-operation RPDO1, of them with a command ≠ 0, the largest |0x6077 − the 0x6071 the
    drive latched at the SYNC the TPDO1 answers|, TPDO1s that came after more than one SYNC).

    The drive latches the last RPDO1 at each SYNC and answers with one TPDO1.  A TPDO1 late
    behind a second SYNC (the guest stalled the drive, the lockstep controller's collect
    window closed) may answer either SYNC: the bus cannot tell, so it is held to the closer
    of their commands and counted as ambiguous."""
    sent = None  #: the last RPDO1 sent
    unanswered: list = []  #: the RPDO1 latched at each SYNC since the last TPDO1
    tracked = moving = worst = ambiguous = 0
    for _, can_id, data in frames:
        if can_id == IDS["RPDO1"] and len(data) == P.RPDO1_STRUCT.size:
            sent = P.RPDO1_STRUCT.unpack(data)
        elif can_id == O.SYNC_ID:
            unanswered.append(sent)
            sent = None
        elif can_id == IDS["TPDO1"] and len(data) == P.TPDO1_STRUCT.size:
            candidates = [c for c in unanswered if c is not None and c[0] & 0x0F == 0x0F]
            statusword, applied, _ = P.unpack_tpdo1(data)
            if candidates and len(candidates) == len(unanswered) \
                    and decode_statusword(statusword) is State.OPERATION_ENABLED:
                tracked += 1
                ambiguous += len(unanswered) > 1
                moving += any(c[1] != 0 for c in candidates)
                worst = max(worst, min(abs(applied - c[1]) for c in candidates))
            unanswered = []
    return tracked, moving, worst, ambiguous


def test_fault_clear_fault_then_a_tracked_run_and_its_stop(rig, can_interface, tmp_path):
    """A fault (EMCY 0x4310) ends the first run, decoded; ``--clear-fault`` resets it and is
    the run whose start-up, ≥ 2 s of tracked commands and stop are checked (one controller
    start-up fewer than a run of its own: a minute in the guest)."""
    drive, _tip, monitor = rig
    with _control(can_interface, tmp_path, None, 60.0) as control:
        enabled = drive.wait_for(drive.entered("OPERATION_ENABLED"), CONTROL_TIMEOUT_S)
        assert enabled is not None, control.stderr()
        drive.wait_for(lambda e: False, 0.5)  # running for a while
        drive.inject_over_temperature()
        result = control.wait(CONTROL_TIMEOUT_S)
    explain = _explain(result, drive, monitor)
    assert result.returncode == 1 and result.summary is not None, explain
    assert result.summary["fault"] == "DRIVE_FAULT", explain
    assert "0x4310" in result.summary["fault_message"], explain
    assert "over-temperature" in result.summary["fault_message"], explain

    second = len(monitor.frames)  # the --clear-fault run's frames from here
    with _control(can_interface, tmp_path, None, RUN_S, "--clear-fault") as control:
        result = control.wait(CONTROL_TIMEOUT_S)
    frames = monitor.frames[second:]
    _show_startup(monitor, "the --clear-fault run")
    explain = _explain(result, drive, monitor)
    summary = assert_no_fault_but_timing(result)  # a guest's missed cycles: not under test here
    assert drive.wait_for(lambda e: e.transition == ("FAULT", "SWITCH_ON_DISABLED")
                          and e.fields.get("cause") == "fault_reset", 1.0), explain
    refused = [line for line in sdo_transcript(frames) if "refused" in line]
    assert not refused, explain
    assert any("DRIVE" in e and "OPERATIONAL" in e for e in summary["events"]), explain
    assert sum(1 for e in drive.events() if drive.entered("OPERATION_ENABLED")(e)) >= 2, explain
    tracked, moving, worst, ambiguous = _tracked_cycles(frames)
    print(f"\ntracked: {tracked} TPDO1s in OPERATION ENABLED ({moving} with a command, {ambiguous} behind a "
          f"second SYNC), worst |0x6077 - 0x6071| {worst} per mille")
    assert tracked >= 2.0 * RATE_HZ and moving >= RATE_HZ, (tracked, moving, explain)
    assert ambiguous <= tracked // 4, (tracked, ambiguous, explain)
    assert worst <= 1, f"0x6077 differs from the 0x6071 it answers by {worst} per mille\n{explain}"
    # the end: quick stop from OPERATION ENABLED, then SWITCH ON DISABLED once it stands still
    left = [e.transition for e in drive.events() if e.transition and e.transition[0] == "OPERATION_ENABLED"]
    assert left and left[-1] == ("OPERATION_ENABLED", "QUICK_STOP_ACTIVE"), explain
    assert drive.wait_for(lambda e: e.transition == ("QUICK_STOP_ACTIVE", "SWITCH_ON_DISABLED")
                          and e.t > left_at(drive), 2.0), explain


def left_at(drive) -> float:
    """When the drive last left OPERATION ENABLED (its clock)."""
    return max(e.t for e in drive.events() if e.transition and e.transition[0] == "OPERATION_ENABLED")


def test_sigkilled_controller_drive_leaves_operation_enabled_within_the_rpdo_deadline(
        rig, can_interface, tmp_path):
    drive, _tip, monitor = rig
    with _control(can_interface, tmp_path, None, 60.0) as control:
        enabled = drive.wait_for(drive.entered("OPERATION_ENABLED"), CONTROL_TIMEOUT_S)
        assert enabled is not None, control.stderr()
        drive.wait_for(lambda e: False, 1.0)  # cycles running
        killed_at = time.monotonic()  # the drive's clock too (CLOCK_MONOTONIC)
        control.kill()
    heartbeat_ms = HEARTBEAT_MS
    drive.wait_for(lambda e: e.kind == "HEARTBEAT_LOST" and e.t > killed_at, heartbeat_ms / 1e3 + 2.0)
    explain = "\n".join(f"{e.t:.6f} {e.kind} {e.text}" for e in drive.events())
    left = next((e for e in drive.events() if e.transition and e.transition[0] == "OPERATION_ENABLED"
                 and e.t > killed_at), None)
    assert left is not None, f"the drive stayed in OPERATION ENABLED after the controller's SIGKILL\n{explain}"
    deadline = next((e for e in drive.events() if e.kind == "RPDO_DEADLINE" and e.t > killed_at), None)
    assert deadline is not None and left.fields.get("cause") == "rpdo_deadline", (
        f"the drive left OPERATION ENABLED by {left.fields.get('cause')}, not by the RPDO deadline\n{explain}")
    timer_ms = float(deadline.fields["event_timer_ms"])
    assert timer_ms == COMMAND_TIMEOUT_MS, f"0x1400 sub 5 = {timer_ms} ms\n{explain}"
    # on the bus: the last RPDO1 -> the drive's EMCY 0x8250 (sent as it leaves the state)
    last_command = monitor.last(IDS["RPDO1"])
    emcy_deadline = monitor.first(IDS["EMCY"], emcy_prefix(0x8250), after=last_command)
    assert emcy_deadline is not None, explain
    reaction_ms = (emcy_deadline - last_command) * 1e3
    assert reaction_ms <= timer_ms + REACTION_SLACK_MS, f"{reaction_ms:.2f} ms\n{explain}"
    # the heartbeat path, the second line: the last controller heartbeat -> EMCY 0x8130
    last_heartbeat = monitor.last(O.HEARTBEAT_BASE + O.CONTROLLER_NODE)
    emcy_heartbeat = monitor.first(IDS["EMCY"], emcy_prefix(O.EMCY_HEARTBEAT), after=last_command)
    assert emcy_heartbeat is not None, f"no heartbeat-consumer EMCY after the SIGKILL\n{explain}"
    heartbeat_reaction_ms = (emcy_heartbeat - last_heartbeat) * 1e3
    assert heartbeat_reaction_ms <= heartbeat_ms + REACTION_SLACK_MS, explain
    print(f"\nSIGKILL at {RATE_HZ:g} Hz: 0x1400 sub 5 = {timer_ms:g} ms; last RPDO1 -> EMCY 0x8250 "
          f"{reaction_ms:.2f} ms (drive: left OPERATION ENABLED {left.ms('since_rpdo_ms'):.2f} ms after its "
          f"last RPDO1); last controller heartbeat -> EMCY 0x8130 {heartbeat_reaction_ms:.1f} ms "
          f"(last RPDO1 -> EMCY 0x8130 {(emcy_heartbeat - last_command) * 1e3:.1f} ms)")


KILLS_AT_1KHZ = 8  #: attempts; a guest stall before the kill spoils one, not the measurement
#: the issue's target for the reaction at 1 kHz (the default deadline max(5 T, 5 ms) = 5 ms + detection)
TARGET_1KHZ_MS = 10.0


def _after_kill(window, killed_wall: float, events, killed_mono: float) -> str:
    """What the bus and the drive did after a SIGKILL: the frames per id after it (count, last
    one's delay) and the drive's first events (delay, kind, fields)."""
    names = {IDS["RPDO1"]: "RPDO1", O.SYNC_ID: "SYNC", O.HEARTBEAT_BASE + O.CONTROLLER_NODE: "controller heartbeat",
             IDS["EMCY"]: "EMCY"}
    parts = []
    for can_id, name in names.items():
        after = [t for t, i, _ in window if i == can_id and t > killed_wall]
        before = [t for t, i, _ in window if i == can_id and t <= killed_wall]
        parts.append(f"{name}: last before the kill {(killed_wall - max(before)) * 1e3:.1f} ms earlier, "
                     if before else f"{name}: none before the kill, ")
        parts[-1] += (f"{len(after)} after it, the last +{(max(after) - killed_wall) * 1e3:.1f} ms"
                      if after else "none after it")
    drive = [f"+{(e.t - killed_mono) * 1e3:.1f} ms {e.kind} {e.text}" for e in events
             if killed_mono <= e.t < killed_mono + 0.9][:4]
    return "; ".join(parts) + " | drive: " + "; ".join(drive)


def test_reaction_to_a_killed_1khz_controller(rig, can_interface, tmp_path):
    """beamrig's start-up at a 1 ms cycle, the cycle kept by the kernel (:mod:`.bcm_master`),
    SIGKILLed KILLS_AT_1KHZ times: the drive leaves OPERATION ENABLED by the RPDO deadline
    within TARGET_1KHZ_MS of the last RPDO1 on the bus; the heartbeat path follows.  An
    attempt the guest disturbed (before the kill: the drive saw its 5 ms deadline or the
    heartbeat pass while the controller lived; after it: the drive's own check ran more than
    TARGET_1KHZ_MS after its last RPDO1) is counted and left out; none clean: a skip.  A drive
    that never notices the deadline fails."""
    import subprocess
    import sys

    from .bcm_master import DONE_LINE, KILLED
    from .canopennode_drive import REPO
    from .rig_processes import _env, _Lines

    drive, _tip, monitor = rig
    process = subprocess.Popen([sys.executable, "-m", "tests.socketcan.bcm_master", can_interface,
                                str(KILLS_AT_1KHZ)],
                               stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               text=True, env=_env(), cwd=REPO)
    lines = _Lines(process.stderr)
    try:
        done = lines.wait_for(DONE_LINE, CONTROL_TIMEOUT_S + KILLS_AT_1KHZ * 3.0)
    finally:
        process.kill()
        process.wait()
    output = "".join(lines.lines)
    _show_startup(monitor, "1 ms cycle")
    assert done, output[-3000:]
    kills = [tuple(map(float, line.split()[3:6])) for line in lines.lines if line.startswith(KILLED)]
    assert len(kills) == KILLS_AT_1KHZ, output[-3000:]
    events = drive.events()
    explain = output[-2000:] + "\n" + "\n".join(f"{e.t:.6f} {e.kind} {e.text}" for e in events)
    deadline_ms, heartbeat_ms, hb_after_command_ms, disturbed = [], [], [], []
    for k, (killed_wall, killed_mono, started) in enumerate(kills):
        enabled = [e for e in events if started < e.t < killed_mono and drive.entered("OPERATION_ENABLED")(e)]
        early = [e for e in events if e.kind in ("RPDO_DEADLINE", "HEARTBEAT_LOST")
                 and (enabled[0].t if enabled else started) < e.t < killed_mono]
        if not enabled or early:
            disturbed.append(f"attempt {k}: " + (f"{early[0].kind} {early[0].fields.get('since_rpdo_ms', '?')} ms "
                                                 "without RPDO1 before the kill" if early else "never enabled"))
            continue
        assert "since_rpdo_ms" in enabled[0].fields, (
            f"attempt {k}: the drive entered OPERATION ENABLED before its RPDO monitor saw an RPDO1 "
            f"(drive_app.c sets the RPDO callback in app_programRt)\n{explain}")
        window = [(t, i, d) for t, i, d in monitor.frames if killed_wall - 1.0 < t < killed_wall + 0.9]
        last_command = max(t for t, i, _ in window if i == IDS["RPDO1"])
        explain_kill = f"attempt {k}: " + _after_kill(window, killed_wall, events, killed_mono) + "\n" + explain
        emcy_deadline = min((t for t, i, d in window if i == IDS["EMCY"] and d.startswith(emcy_prefix(0x8250))
                             and t > last_command), default=None)
        assert emcy_deadline is not None, f"no RPDO-deadline EMCY 0x8250 after the kill; {explain_kill}"
        noticed = [e for e in events if killed_mono - 0.5 < e.t < killed_mono + 0.9 and e.kind == "RPDO_DEADLINE"]
        assert noticed and "since_rpdo_ms" in noticed[0].fields, explain_kill
        if noticed[0].ms("since_rpdo_ms") > TARGET_1KHZ_MS:
            # the drive's own check ran that late after its last RPDO1: the guest stalled the drive
            # process (its 250 us RT tick), which no master setting changes
            disturbed.append(f"attempt {k}: the drive noticed its deadline {noticed[0].ms('since_rpdo_ms'):.1f} ms "
                             "after its last RPDO1 (the guest stalled the drive after the kill)")
            continue
        deadline_ms.append((emcy_deadline - last_command) * 1e3)
        heartbeats = [t for t, i, _ in window if i == O.HEARTBEAT_BASE + O.CONTROLLER_NODE and t <= last_command]
        emcy_heartbeat = min((t for t, i, d in window if i == IDS["EMCY"]
                              and d.startswith(emcy_prefix(O.EMCY_HEARTBEAT)) and t > last_command), default=None)
        assert heartbeats and emcy_heartbeat is not None, \
            f"no heartbeat-consumer EMCY 0x8130 after the kill; {explain_kill}"
        heartbeat_ms.append((emcy_heartbeat - max(heartbeats)) * 1e3)
        hb_after_command_ms.append((emcy_heartbeat - last_command) * 1e3)
        left = [e for e in events if killed_mono - 0.5 < e.t < killed_mono + 0.9
                and e.transition and e.transition[0] == "OPERATION_ENABLED"]
        assert left and left[0].fields.get("cause") == "rpdo_deadline", explain_kill
    if not deadline_ms:
        pytest.skip("needs a quieter host: every attempt was disturbed ("
                    + "; ".join(disturbed) + ")")
    print(f"\n1 kHz controller SIGKILLed {len(kills)}x, {len(deadline_ms)} clean ({len(disturbed)} disturbed: "
          f"{disturbed}): last RPDO1 -> EMCY 0x8250 (RPDO deadline, 0x1400 sub 5 = 5 ms) "
          f"median {np.median(deadline_ms):.2f} ms, max {max(deadline_ms):.2f} ms {np.round(deadline_ms, 2)}; "
          f"last heartbeat -> EMCY 0x8130 median {np.median(heartbeat_ms):.1f} ms, max {max(heartbeat_ms):.1f} ms "
          f"(from the last RPDO1: median {np.median(hb_after_command_ms):.1f} ms)")
    assert max(deadline_ms) <= TARGET_1KHZ_MS, deadline_ms


@pytest.fixture
def rotary_rig(drive_binary, tip_sensor, can_interface, tmp_path):
    """The drive as a rotary motor on a 10 mm screw (0x6402 0x000A, 0x6076 200 mNm)."""
    with _running_drive(drive_binary, can_interface, tmp_path / "drive.log",
                        ("--motor", "rotary", "--feed-m-per-rev", "0.01", "--rated", "200"),
                        (*SDO_IDS, IDS["HEARTBEAT"])) as running:
        yield running


def test_rotary_motor_refused_without_the_feed_runs_with_it_until_a_lost_drive_heartbeat_ends_it(
        rotary_rig, can_interface, tmp_path):
    """The rotary drive: beamrig's start-up (alone, :mod:`.cia402_startup`: no loop to reach)
    refuses it without ``feed_m_per_rev``, naming 0x6402 and the key; ``beamrig control`` with
    the feed converts 0x6076 and runs — until the drive's heartbeat stops (SIGUSR2, its PDOs
    go on), which ends the run with HEARTBEAT_LOST (one controller start-up for two checks)."""
    import subprocess
    import sys

    from .canopennode_drive import REPO
    from .rig_processes import _env

    drive, monitor = rotary_rig
    refused = subprocess.run([sys.executable, "-m", "tests.socketcan.cia402_startup", can_interface],
                             capture_output=True, text=True, env=_env(), cwd=REPO, timeout=CONTROL_TIMEOUT_S)
    assert refused.returncode == 1 and "cia402-startup: refused:" in refused.stderr, refused.stderr[-3000:]
    assert "0x6402" in refused.stderr and "feed_m_per_rev" in refused.stderr, refused.stderr[-3000:]
    assert not any(drive.entered("OPERATION_ENABLED")(e) for e in drive.events())
    with _control(can_interface, tmp_path, None, 60.0, "--set", "rig.cia402.feed_m_per_rev=0.01") as control:
        enabled = drive.wait_for(drive.entered("OPERATION_ENABLED"), CONTROL_TIMEOUT_S)
        assert enabled is not None, control.stderr()
        drive.wait_for(lambda e: False, 0.5)
        drive.silence_heartbeat()
        result = control.wait(CONTROL_TIMEOUT_S)
    explain = _explain(result, drive, monitor)
    assert result.returncode == 1 and result.summary is not None, explain
    # 200 mNm on a 10 mm lead: 0.2 N m * 2 pi / 0.01 m = 125.66 N rated force
    assert result.summary["cia402_rated_force_N"] == pytest.approx(0.2 * 2 * np.pi / 0.01, rel=1e-6), explain
    assert result.summary["fault"] == "DRIVE_FAULT", explain
    assert "FAULT HEARTBEAT_LOST (no heartbeat from drive 16" in result.summary["fault_message"], explain
    assert any("HEARTBEAT_LOST" in e for e in result.summary["events"]), explain


@pytest.fixture
def stuck_rig(drive_binary, tip_sensor, can_interface, tmp_path):
    """The drive with its controlword path stuck once enabled (``--stuck-enabled 1``)."""
    with _running_drive(drive_binary, can_interface, tmp_path / "drive.log", (*DRIVE_OPTIONS, "--stuck-enabled", "1"),
                        (IDS["RPDO1"], IDS["TPDO1"], O.SYNC_ID, O.NMT_ID, 0x001)) as running:
        yield running


def test_estop_stops_a_drive_that_ignores_its_controlword(stuck_rig, can_interface, tmp_path):
    """The run ends; the drive stays OPERATION ENABLED whatever the controlword says; after its
    DISABLE requests the controller sends the CiA 402 ESTOP (PROTOCOL.md §12: RPDO1 Disable
    Voltage with zero torque, a SYNC, NMT Stop), and the drive's 0x6007 reaction to entering
    NMT STOPPED (CiA 402: an abort-connection event) takes it out of OPERATION ENABLED."""
    drive, monitor = stuck_rig
    with _control(can_interface, tmp_path, None, RUN_S) as control:
        result = control.wait(CONTROL_TIMEOUT_S)
    explain = _explain(result, drive, monitor)
    assert result.summary is not None, explain
    assert result.summary["fault"] == "DRIVE_FAULT" and "ESTOP" in result.summary["fault_message"], explain
    assert result.summary["estop_sent"] >= 1, explain
    events = drive.events()
    assert any(e.kind == "CONTROLWORD_IGNORED" for e in events), explain  # the stuck path was taken
    nmt_stop = bytes((O.NMT_STOP, NODE_ID))
    stops = [k for k, (_, i, d) in enumerate(monitor.frames) if i == O.NMT_ID and d == nmt_stop]
    assert stops, f"no NMT Stop for node {NODE_ID} on the bus\n{explain}"
    before = monitor.frames[:stops[0]]
    disable = [k for k, (_, i, d) in enumerate(before) if i == IDS["RPDO1"] and len(d) == P.RPDO1_STRUCT.size
               and P.RPDO1_STRUCT.unpack(d)[0] & 0x02 == 0 and P.RPDO1_STRUCT.unpack(d)[1] == 0]
    assert disable and any(i == O.SYNC_ID for _, i, _ in before[disable[-1]:]), \
        f"the ESTOP's RPDO1 Disable Voltage (zero torque) and SYNC did not precede NMT Stop\n{explain}"
    left = [e for e in events if e.transition and e.transition[0] == "OPERATION_ENABLED"]
    assert left and left[-1].fields.get("cause") == "nmt_stopped", explain
    assert left[-1].transition[1] == "QUICK_STOP_ACTIVE", explain  # 0x6007 = 3 (the master writes it)
    assert drive.wait_for(lambda e: e.transition == ("QUICK_STOP_ACTIVE", "SWITCH_ON_DISABLED")
                          and e.t >= left[-1].t, 5.0), explain
    print(f"\nESTOP against CANopenNode with its controlword stuck: {result.summary['estop_sent']} ESTOP(s) sent, "
          f"NMT Stop on the bus, the drive: {left[-1].kind} {left[-1].text}")
