"""The controller's heartbeat on a CiA 402 bus is CiA 301's (DLC 1), and the simulated
drive's consumer takes only that, as CANopenNode's does (``CO_HBcons_receive``: DLC == 1).

Before issue 21 the controller sent beamrig's 3-byte heartbeat on 0x701 and the simulated
drive accepted it: a CANopenNode drive never started supervising the controller.
"""

from beamrig import config
from beamrig.cia402 import objects as O
from beamrig.cia402.sim_drive import SimulatedDrive
from tests.cia402.helpers import run_loop
from tests.rig.live import RIG_CONFIG, rig_cfg

HEARTBEAT_MS = 250


def _supervising_drive():
    """A simulated drive whose consumer (0x1016) watches node 1 with HEARTBEAT_MS, enabled."""
    settings = config.load(RIG_CONFIG, ["rig.drive=cia402"]).rig.cia402
    sent = []
    sim = SimulatedDrive(settings, lambda can_id, data: sent.append((can_id, data)))
    sim.start()
    sim.node.sdo[O.CONSUMER_HEARTBEAT][1].raw = O.CONTROLLER_NODE << 16 | HEARTBEAT_MS
    sim.node.sdo[O.ABORT_CONNECTION].raw = O.ABORT_CODES["disable_voltage"]
    for cw in (0x06, 0x07, 0x0F):
        sim.node.sdo[O.CONTROLWORD].raw = cw
    assert sim.state.name == "OPERATION_ENABLED"
    return sim, sent


def _silence(sim, since: float) -> None:
    """The drive's own work for 1 s after ``since`` without a heartbeat, in 10 ms steps."""
    for step in range(1, 101):
        sim.poll(since + step * 0.01)


def test_a_heartbeat_of_another_length_is_ignored_and_starts_no_supervision():
    sim, _ = _supervising_drive()
    for data in (bytes((0x05, 1, 0)), b"", bytes((0x05, 0))):  # beamrig's 3 bytes; 0; 2
        sim.handle(O.CONTROLLER_HEARTBEAT, data, 0.0)
    _silence(sim, 0.0)
    assert sim.ignored_heartbeats == 3
    assert sim.state.name == "OPERATION_ENABLED"  # never supervised: nothing to lose
    assert not sim.faults


def test_supervision_starts_with_the_first_one_byte_heartbeat_and_reacts_to_its_loss():
    sim, sent = _supervising_drive()
    sim.handle(O.CONTROLLER_HEARTBEAT, bytes((0x05, 1, 0)), 0.0)  # ignored
    sim.handle(O.CONTROLLER_HEARTBEAT, b"\x05", 0.5)
    sim.poll(0.5 + HEARTBEAT_MS / 1000 - 0.01)
    assert sim.state.name == "OPERATION_ENABLED"
    sim.poll(0.5 + HEARTBEAT_MS / 1000 + 0.01)
    assert sim.state.name == "SWITCH_ON_DISABLED"  # 0x6007 = 2, disable voltage
    assert [code for code, _ in sim.faults] == [O.EMCY_HEARTBEAT]
    assert any(can_id == O.EMCY_BASE + sim.node_id for can_id, _ in sent)


def test_a_boot_up_of_the_controller_ends_supervision_until_its_next_heartbeat():
    sim, _ = _supervising_drive()
    sim.handle(O.CONTROLLER_HEARTBEAT, b"\x05", 0.0)
    sim.handle(O.CONTROLLER_HEARTBEAT, b"\x00", 0.1)  # the controller restarted
    _silence(sim, 0.1)
    assert sim.state.name == "OPERATION_ENABLED"


def test_the_controller_sends_a_one_byte_heartbeat_to_a_cia402_drive():
    cfg = rig_cfg("rig.drive=cia402")
    heartbeats = []

    def before(node, plant):
        send = node._send

        def recording(can_id, data):
            if can_id == O.CONTROLLER_HEARTBEAT:
                heartbeats.append(bytes(data))
            return send(can_id, data)

        node._send = recording

    summary, _, plant, _ = run_loop(cfg, duration_s=0.5, before=before)
    assert summary["fault"] is None
    assert heartbeats and set(heartbeats) == {b"\x05"}  # DLC 1, NMT OPERATIONAL
    assert plant.drive.sim.ignored_heartbeats == 0
    assert plant.drive.sim._heartbeat_seen_s is not None  # the drive supervises the controller
