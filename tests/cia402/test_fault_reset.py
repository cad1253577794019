"""A drive in FAULT at start: the run stops naming its code; only --clear-fault resets it."""

import pytest

from tests.cia402.helpers import run_loop
from tests.rig.live import rig_cfg


def _faulted(node, plant):
    plant.drive.sim.start()
    plant.drive.sim.fault(0x2310, "over-current (test)")
    plant.drive.sim.table.tick()  # FAULT REACTION ACTIVE → FAULT before the master looks


@pytest.mark.parametrize("clear_fault", [False, True])
def test_fault_reset_only_when_asked(clear_fault):
    cfg = rig_cfg("rig.drive=cia402")
    summary, node, plant, commands = run_loop(cfg, duration_s=0.5, before=_faulted, clear_fault=clear_fault)
    if not clear_fault:
        assert summary["fault"] == "DRIVE_FAULT"
        assert "0x2310 over-current" in summary["fault_message"]
        assert "--clear-fault" in summary["fault_message"]
        assert plant.drive.sim.state.name == "FAULT" and not commands
    else:
        assert summary["fault"] is None, summary["fault_message"]
        assert len(commands) >= 24  # 0.5 s at 50 Hz under control
        assert (0, "fault reset") in plant.drive.sim.faults
        assert any("fault reset" in e.message for e in node.events)


def test_a_drive_that_does_not_answer_ends_the_run_before_its_first_cycle():
    from beamrig.protocol.bus import open_bus
    from beamrig.rig.controller import ControllerNode
    from tests.rig.live import unique_bus

    with open_bus(unique_bus(), filters=None) as bus:
        node = ControllerNode(rig_cfg("rig.drive=cia402", "rig.cia402.boot_timeout_s=0.5"), bus, duration_s=1.0)
        summary = node.run().to_json()
    assert summary["fault"] == "DRIVE_FAULT" and summary["cycles"] == 0
    assert "start-up failed" in summary["fault_message"] and "SDO read of 0x1000" in summary["fault_message"]


@pytest.mark.parametrize("clear_fault", [False, True])
def test_the_native_drive_too_is_reset_only_when_asked(clear_fault):
    from beamrig.protocol import frames as F

    def faulted(node, plant):
        plant.drive.raise_fault(F.FaultCode.OVERCURRENT)

    summary, node, plant, commands = run_loop(rig_cfg(), duration_s=0.5, before=faulted, clear_fault=clear_fault)
    if clear_fault:
        assert summary["fault"] is None, summary["fault_message"]
        assert len(commands) >= 24 and any("CLEAR_FAULT" in e.message for e in node.events)
    else:
        assert summary["fault"] == "DRIVE_FAULT" and "OVERCURRENT" in summary["fault_message"]
