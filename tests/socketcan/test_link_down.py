"""The interface goes down while the loop runs (``ip link set IFACE down``).

What must happen: the controller stops commanding (the drive's own command
watchdog covers the bus side), reports a fault with a clear event, exits 1 and
leaves a readable log.  The interface is brought back up afterwards whatever
the outcome, so the rest of the suite still has it.
"""

from __future__ import annotations

import subprocess
import time

import pytest

from .rig_processes import started_rig, wait_until_enabled

pytestmark = [pytest.mark.socketcan, pytest.mark.slow]

RATE_HZ = 50.0
RUNNING_BEFORE_DOWN_S = 1.0
#: longer than the lockstep drive's stall limit (LOCKSTEP_STALL_S = 2 s, rig/sync_clock.py):
#: the silence it rides through before its watchdog runs
DOWN_FOR_S = 3.0


def _link(iface: str, state: str) -> None:
    subprocess.run(["ip", "link", "set", iface, state], check=True, capture_output=True, timeout=30)


@pytest.fixture(scope="module")
def link_down_run(can_interface, can_admin, tmp_path_factory):
    if not can_admin:
        pytest.skip("needs root to take the interface down (ip link set … down)")
    log = tmp_path_factory.mktemp("link-down") / "down.mcap"
    with started_rig(can_interface, RATE_HZ, 60.0, log) as (plant, control):
        try:
            wait_until_enabled(can_interface)
            time.sleep(RUNNING_BEFORE_DOWN_S)
            _link(can_interface, "down")
            time.sleep(DOWN_FOR_S)
        finally:
            _link(can_interface, "up")
            finished = control.wait(timeout=120)
        drive = plant.stop()
    return finished, log, drive


def test_interface_down_stops_the_loop_with_a_fault(link_down_run):
    from beamrig.log.reader import read_log

    finished, log, _ = link_down_run
    assert finished.returncode == 1, finished.describe()
    assert finished.summary is not None, f"no JSON summary: {finished.describe()}"
    assert finished.summary["fault"] is not None
    assert finished.summary["fault_message"], finished.summary
    assert any("down" in e.lower() or "network" in e.lower() for e in finished.summary["events"]), \
        finished.summary["events"]
    events = read_log(log).events
    assert any(e.level == "error" for e in events), [e.name for e in events]


def test_interface_down_leaves_a_readable_log(link_down_run):
    from beamrig.log.reader import read_log

    finished, log, _ = link_down_run
    contents = read_log(log)
    assert contents.clean
    assert "ENABLED" in [e.name for e in contents.events]
    # every cycle the loop ran is in the log, counted in cycles: a host that stalls the
    # guest runs fewer of them in RUNNING_BEFORE_DOWN_S (seen: 50 cycles, 259 skipped)
    assert finished.summary is not None, finished.describe()
    assert len(contents.steps) == finished.summary["cycles"] > 0


def test_the_drive_goes_safe_on_its_own(link_down_run):
    """Seen from the plant: SYNC and commands stop, its watchdog faults the drive (zero force)
    once the silence outlasts the stall limit."""
    _, _, drive = link_down_run
    assert drive.summary is not None, drive.describe()
    assert drive.summary["drive_state"] == "FAULT"
    assert drive.summary["drive_fault"] in ("SYNC_TIMEOUT", "COMMAND_TIMEOUT", "HEARTBEAT_LOST")
