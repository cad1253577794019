"""Drive state is supervised (issue 28, item 2): a drive that leaves ENABLED without a
FAULT ends the run with DRIVE_DISABLED, native and CiA 402."""

from __future__ import annotations

import threading
import time

import pytest

from beamrig.protocol import frames as F
from tests.cia402.helpers import run_loop
from tests.rig.live import rig_cfg

pytestmark = pytest.mark.quiet  # wall-clock timing: runs alone under the default run's -n 2 (tests/conftest.py)


def _after_running(node, action, cycles: int = 25):
    """Run ``action()`` once the loop has been RUNNING for ``cycles`` cycles."""
    def watch():
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end:
            if node.status.phase.name == "RUNNING" and node._cycle - node.run_start_cycle >= cycles:
                action()
                return
            time.sleep(0.002)
    threading.Thread(target=watch, daemon=True).start()


def test_a_native_drive_that_reports_disabled_while_running_is_a_drive_disabled_fault():
    marks = {}

    def before(node, plant):
        def disable():  # the drive drops out on its own: no FAULT, no EMCY
            marks["cycle"] = node._cycle
            plant.drive.machine.state = F.DriveState.DISABLED
            plant.drive.machine.force_n = 0.0
        _after_running(node, disable)
        fail = node._fail

        def first_fault(code, message):
            marks.setdefault("fault_cycle", node._cycle)
            fail(code, message)
        node._fail = first_fault

    summary, node, plant, _ = run_loop(rig_cfg(), duration_s=5.0, before=before)
    assert summary["fault"] == "DRIVE_DISABLED", summary["fault_message"]
    assert "DISABLED" in summary["fault_message"]
    # within the status timeout (5 cycles), plus the reply in flight
    assert marks["fault_cycle"] - marks["cycle"] <= F.STATUS_TIMEOUT_CYCLES + 2


def test_a_cia402_drive_that_leaves_operation_enabled_without_a_fault_is_drive_disabled():
    def before(node, plant):
        _after_running(node, plant.drive.sim.table.disable_voltage)  # a disable-voltage input: no EMCY

    summary, node, plant, _ = run_loop(rig_cfg("rig.drive=cia402"), duration_s=5.0, before=before)
    assert summary["fault"] == "DRIVE_DISABLED", summary["fault_message"]
    assert plant.drive.sim.force_n == 0.0


def test_a_drive_disabled_while_its_status_comes_a_cycle_late_is_still_drive_disabled():
    """Every DRIVE_STATUS 1.3 periods after its SYNC: the status is never this cycle's (its age
    stays 1, no status timeout), and the rule still counts the cycles whose newest status is
    not ENABLED. Counting only this cycle's statuses, such a drive ran on DISABLED unnoticed."""
    from beamrig.rig.faults import FaultPlan
    from tests.rig.live import realtime_cfg, run_pair

    marks = {}

    def during(node, plant):
        def disable():
            marks["cycle"] = node._cycle
            plant.drive.machine.state = F.DriveState.DISABLED
            plant.drive.machine.force_n = 0.0
        _after_running(node, disable)

    late = FaultPlan(delay=1.0, delay_s=1.3 / 50, only_ids=frozenset({F.DRIVE_STATUS.can_id}))
    summary, node, plant = run_pair(realtime_cfg(), duration_s=5.0, during=during, plant_kwargs={"faults": late})
    assert "cycle" in marks, "the drive was never RUNNING"
    assert summary["fault"] == "DRIVE_DISABLED", summary["fault_message"]
    assert node.state.status_age >= 1  # the statuses were late throughout
