"""The RPDO deadline: the master writes 0x1400 sub 5 = command_timeout_ms (default
max(5 T, 5 ms)) and reads it back; the simulated drive, counting lockstep cycles, leaves
OPERATION ENABLED within that deadline after the commands stop (0x6007 reaction, EMCY
0x8250), long before the heartbeat (heartbeat_ms) would notice.
"""

import pytest

from beamrig import config
from beamrig.cia402 import objects as O
from beamrig.cia402.master import command_timeout_ms
from beamrig.errors import ConfigError
from tests.cia402.helpers import run_loop
from tests.rig.live import RIG_CONFIG, rig_cfg

SILENT_AFTER = 20  #: running cycles before the controller's commands (RPDO1) stop
#: the state after the SYNC that reacted (its automatic transition may follow within it)
LEFT_FOR = {"fault": ("FAULT_REACTION_ACTIVE", "FAULT"),
            "quick_stop": ("QUICK_STOP_ACTIVE", "SWITCH_ON_DISABLED")}


@pytest.mark.parametrize(("option", "timeout_ms"), [("quick_stop", None), ("fault", 60)])
def test_the_drive_leaves_operation_enabled_within_the_deadline_after_the_commands_stop(option, timeout_ms):
    overrides = ["rig.drive=cia402", f"rig.cia402.abort_connection={option}"]
    if timeout_ms is not None:
        overrides.append(f"rig.cia402.command_timeout_ms={timeout_ms}")
    cfg = rig_cfg(*overrides)
    period_s = 1.0 / cfg.rig.rate_hz
    deadline_ms = command_timeout_ms(cfg.rig.cia402, round(1e6 * period_s))
    assert deadline_ms == (timeout_ms or 100)  # 50 Hz: 5 T = 100 ms
    rpdo_id = O.RPDO1_BASE + cfg.rig.cia402.node_id
    received, states = [], []

    def before(node, plant):
        sim, send, handle, sync = plant.drive.sim, node._send, plant.drive.sim.handle, plant.drive.sim.on_sync

        def silent_send(can_id, data):
            running_for = node._cycle - node.run_start_cycle
            if can_id == rpdo_id and node.status.phase.name == "RUNNING" and running_for >= SILENT_AFTER:
                return True  # the commands stop; SYNC and the heartbeat go on
            return send(can_id, data)

        def recording_handle(can_id, data, now):
            if can_id == rpdo_id:
                received.append(sim.syncs)
            handle(can_id, data, now)

        def recording_sync(*args):
            sync(*args)
            if not states or states[-1][1] != sim.state.name:
                states.append((sim.syncs, sim.state.name))

        node._send, sim.handle, sim.on_sync = silent_send, recording_handle, recording_sync

    summary, node, plant, _ = run_loop(cfg, duration_s=3.0, before=before)
    enabled = next(i for i, (_, state) in enumerate(states) if state == "OPERATION_ENABLED")
    reacted, state = states[enabled + 1]
    assert state in LEFT_FOR[option]
    last = max(cycle for cycle in received if cycle < reacted)
    # the first SYNC whose clock is beyond the deadline: D < (reacted − last)·T ≤ D + T
    assert deadline_ms * 1e-3 < (reacted - last) * period_s <= deadline_ms * 1e-3 + period_s + 1e-9
    assert (reacted - last) * period_s < cfg.rig.cia402.heartbeat_ms * 1e-3  # the first line, not the heartbeat
    codes = [code for code, _ in plant.drive.sim.faults]
    assert O.EMCY_RPDO_TIMEOUT in codes and O.EMCY_HEARTBEAT not in codes
    assert plant.drive.sim.force_n == 0.0
    assert summary["fault"] == "DRIVE_FAULT"
    assert "COMMAND_TIMEOUT" in summary["fault_message"] or "0x8250" in summary["fault_message"]
    report = " ".join(e.message for e in node.eventlog.events if e.name == "DRIVE")
    assert f"0x1400 sub 5 = {deadline_ms} ms" in report and "0x605E 0 (torque off)" in report
    assert "0x605A 2 (quick stop, then disabled)" in report


def test_the_default_deadline_is_five_periods_and_never_below_5_ms():
    settings = config.load(RIG_CONFIG, ["rig.drive=cia402"]).rig.cia402
    assert [command_timeout_ms(settings, us) for us in (1000, 500, 3000, 20000, 333)] == [5, 5, 15, 100, 5]
    assert command_timeout_ms(config.load(RIG_CONFIG, ["rig.drive=cia402", "rig.cia402.command_timeout_ms=7"])
                              .rig.cia402, 1000) == 7


@pytest.mark.parametrize(("value", "why"), [(0, "1..65535"), (70000, "1..65535"), (1, "two loop periods")])
def test_a_bad_command_timeout_is_one_error_naming_the_key(value, why):
    with pytest.raises(ConfigError, match=rf"rig\.cia402\.command_timeout_ms: .*{why}"):
        config.load(RIG_CONFIG, ["rig.drive=cia402", f"rig.cia402.command_timeout_ms={value}"])



def test_a_drive_without_the_optional_objects_runs_and_the_report_says_so():
    """0x605A, 0x605E, 0x6402 and RPDO1's sub 5 absent (CiA 301 abort 0x0602xxxx/0x0609xxxx):
    no failure, but the start report names each, and the heartbeat is the only line."""
    cfg = rig_cfg("rig.drive=cia402")

    n = cfg.rig.cia402.node_id
    absent = {(O.QUICK_STOP_OPTION, 0): 0x06020000, (O.FAULT_REACTION_OPTION, 0): 0x06020000,
              (O.MOTOR_TYPE, 0): 0x06020000, (O.RPDO_COMM_BASE, O.RPDO_EVENT_TIMER): 0x06090011}

    def before(node, plant):
        sim, handle = plant.drive.sim, plant.drive.sim.handle

        def lacking(can_id, data, now):  # the drive's SDO server aborts requests for these
            request = can_id == O.SDO_RX_BASE + n and data[0] >> 5 in (1, 2)
            code = absent.get((int.from_bytes(data[1:3], "little"), data[3])) if request else None
            if code is not None:
                sim.network.send_message(O.SDO_TX_BASE + n, bytes((0x80, *data[1:4])) + code.to_bytes(4, "little"))
                return
            handle(can_id, data, now)

        sim.handle = lacking

    summary, node, plant, _ = run_loop(cfg, duration_s=0.5, before=before)
    assert summary["fault"] is None, summary["fault_message"]
    report = " ".join(e.message for e in node.eventlog.events if e.name == "DRIVE")
    assert "0x605A absent (the drive's own)" in report and "0x605E absent (the drive's own)" in report
    assert "0x6402 absent: linear motor" in report
    assert "0x1400 sub 5 absent (the drive's own): NO command deadline" in report
    assert plant.drive.sim._deadlines == {}  # (the master could not write it)
