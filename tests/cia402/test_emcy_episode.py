"""A drive fault is named by the first EMCY of its episode, not by the ones that follow it.

After a fault a CANopen drive sends more EMCYs of its own (CANopenNode: 0x8100 when the
SYNCs stop, 0x8250 at the RPDO deadline): they are events, never the cause.  An episode
lasts until the drive is enabled again.  A bus warning (0x8100: CANopenNode's SYNC timeout,
which a slow master raises every cycle) does not name a fault that comes while it is open,
and leaves the episode when the drive reports no error left (code 0x0000, register 0); a
fault code does not (CANopenNode's default error register leaves the application's errors
out, so its "no error left" can come while the fault stands).
"""

import pytest

from beamrig.cia402 import objects as O
from tests.cia402.helpers import run_loop
from tests.rig.live import rig_cfg

ENABLED_FOR = 10  #: SYNCs in OPERATION ENABLED before the fault
COMMS = 0x8100  #: CiA 301 communication error (CANopenNode's SYNC timeout)


def _fault_after(emcys_before, emcys_with):
    """``before`` hook: EMCYs (code, register) once, right after the drive boots, and, after
    ENABLED_FOR SYNCs in OPERATION ENABLED, the travel fault followed by ``emcys_with``."""

    def before(node, plant):
        sim = plant.drive.sim  # the plant node composes its simulated CiA 402 drive
        sync = sim.on_sync
        enabled = [0]

        def faulting_sync(*args):
            if sim.syncs == 0:
                for code, register in emcys_before:
                    sim.node.emcy.send(code, register)
            if sim.state.name == "OPERATION_ENABLED":
                enabled[0] += 1
                if enabled[0] == ENABLED_FOR:
                    sim.fault(O.EMCY_TRAVEL, "travel limit (test)")
                    for code, register in emcys_with:
                        sim.node.emcy.send(code, register)  # in the same cycle, before the TPDO1
            sync(*args)

        sim.on_sync = faulting_sync

    return before


def _run(before):
    summary, node, _, _ = run_loop(rig_cfg("rig.drive=cia402"), duration_s=2.0, before=before)
    emcys = [e.message for e in node.eventlog.events if e.name == "EMCY"]
    return summary, emcys


def test_a_later_emcy_does_not_replace_the_fault_s_cause():
    summary, emcys = _run(_fault_after([], [(COMMS, 0x11)]))
    message = summary["fault_message"]
    assert summary["fault"] == "DRIVE_FAULT" and "FAULT TRAVEL_LIMIT" in message, message
    assert "0x603F 0x7300" in message and "with EMCY 0x8100" in message
    # the cause is an event; the EMCY after it within the event log's repeat window only counted
    # (rig/events.py: a flood costs a counter), and named in the fault message above
    assert any("0x7300" in m for m in emcys) and summary["cia402_emcy"] == 2


@pytest.mark.parametrize("closed_by", ["error reset", "enable"])
def test_an_episode_closes_and_the_next_fault_is_named_by_its_own_code(closed_by):
    # a warning at boot (no state change); closed by the drive's "no error left" or by the enable
    before = [(COMMS, 0x11), (0x0000, 0x00)] if closed_by == "error reset" else [(COMMS, 0x11)]
    summary, _ = _run(_fault_after(before, []))
    message = summary["fault_message"]
    assert summary["fault"] == "DRIVE_FAULT" and "FAULT TRAVEL_LIMIT" in message, message
    assert "0x603F 0x7300" in message and "0x8100" not in message


def test_a_bus_warning_open_when_the_fault_comes_does_not_name_it():
    def before(node, plant):
        sim = plant.drive.sim  # the plant node composes its simulated CiA 402 drive
        sync = sim.on_sync
        enabled = [0]

        def faulting_sync(*args):
            if sim.state.name == "OPERATION_ENABLED":
                enabled[0] += 1
                if enabled[0] == ENABLED_FOR:
                    sim.node.emcy.send(COMMS, 0x11)  # the SYNC timeout, then the fault
                    sim.fault(O.EMCY_TRAVEL, "travel limit (test)")
                    sim.node.emcy.send(0x0000, 0x00)  # the timeout cleared, the register says nothing
            sync(*args)

        sim.on_sync = faulting_sync

    summary, _ = _run(before)
    message = summary["fault_message"]
    assert "FAULT TRAVEL_LIMIT" in message and "0x603F 0x7300" in message and "0x8100" not in message


def test_a_no_error_left_emcy_after_the_fault_does_not_erase_its_cause():
    # the order the CANopenNode drive sent in the guest: SYNC timeout, the fault, then the late
    # SYNC clears the timeout with code 0 and a register of 0 (its fault bit is not in it)
    summary, _ = _run(_fault_after([], [(0x0000, 0x00)]))
    message = summary["fault_message"]
    assert "FAULT TRAVEL_LIMIT" in message and "0x603F 0x7300" in message, message
