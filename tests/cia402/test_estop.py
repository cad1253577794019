"""ESTOP for a CiA 402 drive that does not disable: beamrig's ESTOP frame (0x001) means
nothing to a CANopen drive, so the controller sends RPDO1 Disable Voltage, a SYNC and NMT
Stop, whose 0x6007 reaction stops even a drive that ignores its controlword."""

from __future__ import annotations

import can
import pytest

from beamrig.cia402 import objects as O
from beamrig.cia402.sim_drive import SimulatedDrive
from beamrig.cia402.state import State
from beamrig.protocol import frames as F
from tests.cia402.helpers import run_loop
from tests.rig.live import rig_cfg


@pytest.mark.long  # the lockstep stop waits out the silenced drive: ≈ 20 s here
def test_a_cia402_drive_that_will_not_disable_is_stopped_by_nmt_stop(monkeypatch):
    real = SimulatedDrive._controlword

    def stuck(self, cw):  # once enabled, no controlword takes it out of OPERATION ENABLED
        if self.table.state is not State.OPERATION_ENABLED:
            real(self, cw)

    monkeypatch.setattr(SimulatedDrive, "_controlword", stuck)
    seen: list[tuple[int, bytes]] = []

    def watch(node, plant):
        send = node._send  # every frame of the node and its backend goes through it

        def sending(can_id, data):
            seen.append((can_id, bytes(data)))
            return send(can_id, data)

        node._send = sending

    summary, node, plant, _ = run_loop(rig_cfg("rig.drive=cia402"), duration_s=1.0, before=watch)
    assert summary["fault"] == "DRIVE_FAULT", summary["fault_message"]
    assert "still ENABLED after 10 DISABLE requests" in summary["fault_message"]
    assert summary["estop_sent"] >= 1 and summary["fault_message"].endswith("ESTOP sent")
    node_id = plant.drive.sim.node_id
    assert (O.NMT_ID, bytes((O.NMT_STOP, node_id))) in seen  # NMT Stop to the drive
    assert any(i == F.ESTOP.can_id for i, _ in seen)  # and beamrig's own ESTOP for its nodes
    sim = plant.drive.sim
    assert sim.state is not State.OPERATION_ENABLED and sim.force_n == 0.0
    assert any(code == O.EMCY_COMMUNICATION for code, _ in sim.faults)  # its 0x6007 reaction


def test_beamrigs_estop_frame_alone_does_not_stop_a_cia402_drive():
    """The simulated drive is as deaf to 0x001 as a real one (it stopped on it before)."""

    def intrude(node, plant):
        sync = plant.drive.sim.on_sync
        sent = [False]

        def with_estop(*args):
            if plant.drive.sim.state is State.OPERATION_ENABLED and not sent[0]:
                sent[0] = True
                with can.Bus(interface="virtual", channel=node.bus.channel_id) as other:
                    other.send(can.Message(arbitration_id=F.ESTOP.can_id, is_extended_id=False,
                                           data=b"\x03\x00"))
            sync(*args)

        plant.drive.sim.on_sync = with_estop

    summary, _, plant, _ = run_loop(rig_cfg("rig.drive=cia402"), duration_s=1.0, before=intrude)
    assert plant.drive.fault is F.FaultCode.NONE
