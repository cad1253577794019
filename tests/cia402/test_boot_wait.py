"""Start-up that waits for the drive: its boot-up (or heartbeat, or an SDO answer) within
rig.cia402.boot_timeout_s, unanswered SDO requests repeated within it, and a refusal that
names what it waited for.

Before issue 21 the first SDO gave up after one 1 s timeout: a drive still starting (the
simulated one in the QEMU guest of the SocketCAN suite) failed the run with "SDO 0x1000
failed: No SDO response received".
"""

import pytest

from beamrig.cia402 import objects as O
from beamrig.protocol.bus import open_bus
from beamrig.rig.controller import ControllerNode
from tests.cia402.helpers import run_loop
from tests.rig.live import rig_cfg, unique_bus

DELAY_S = 5.0


def _drive_report(node) -> str:
    return " ".join(e.message for e in node.eventlog.events if e.name == "DRIVE")


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_a_drive_that_starts_5_s_late_is_waited_for_and_the_run_passes():
    cfg = rig_cfg("rig.drive=cia402")
    summary, node, plant, commands = run_loop(cfg, duration_s=1.0, plant_delay_s=DELAY_S)
    assert summary["fault"] is None, summary["fault_message"]
    assert plant.drive.sim.state.name in ("SWITCH_ON_DISABLED", "QUICK_STOP_ACTIVE") and commands
    report = _drive_report(node)
    # its boot-up, or its answer to a request queued while it started (whichever it sent first)
    assert "(boot-up or heartbeat on 0x710)" in report or "(SDO answer on 0x590)" in report
    found_after = float(report.split("drive found after ")[1].split(" s")[0])
    assert DELAY_S - 0.5 <= found_after < DELAY_S + 5.0


def test_unanswered_sdo_requests_are_repeated_within_the_start_up_limit():
    cfg = rig_cfg("rig.drive=cia402")
    sdo_rx = O.SDO_RX_BASE + cfg.rig.cia402.node_id
    requests = []

    def before(node, plant):
        handle = plant.drive.sim.handle

        def deaf_twice(can_id, data, now):
            if can_id == sdo_rx and data[0] != 0x80:  # (the client's abort after a timeout: not counted)
                requests.append(bytes(data))
                if len(requests) in (3, 4):  # the drive misses two requests in the middle
                    return
            handle(can_id, data, now)

        plant.drive.sim.handle = deaf_twice

    summary, node, _, _ = run_loop(cfg, duration_s=0.5, before=before)
    assert summary["fault"] is None, summary["fault_message"]
    assert "2 unanswered SDO requests repeated" in _drive_report(node)
    assert requests[2][:4] == requests[3][:4] == requests[4][:4]  # the same request, three times


def test_no_drive_within_the_limit_is_one_error_naming_what_was_awaited():
    cfg = rig_cfg("rig.drive=cia402", "rig.cia402.boot_timeout_s=1.5")
    with open_bus(unique_bus(), filters=None) as bus:
        summary = ControllerNode(cfg, bus, duration_s=1.0).run().to_json()
    assert summary["fault"] == "DRIVE_FAULT" and summary["cycles"] == 0
    message = summary["fault_message"]
    assert "drive start-up failed" in message and "rig.cia402.boot_timeout_s = 1.5 s" in message
    assert "boot-up or heartbeat on 0x710" in message and "0x1000 (0x610 → 0x590)" in message
