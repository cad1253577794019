"""Conformance: the simulated drive driven by canopen's own master objects only.

A third-party tool's view: ``canopen.RemoteNode`` with the shipped EDS, SDO reads and
writes (0x1000, 0x6502, 0x6040/0x6041, 0x6060/0x6061), PDO configuration with
``PdoMap``, NMT commands and the heartbeat; the drive is served by
:class:`~beamrig.rig.plant_node.PlantNode` with the CiA 402 drive in a thread (realtime mode, wall clock).
"""

import threading

import can
import canopen
import pytest
from canopen.sdo import SdoAbortedError

from beamrig import config
from beamrig.cia402 import objects as O
from beamrig.rig.plant_node import PlantNode
from beamrig.protocol.bus import open_bus
from tests.rig.live import RIG_CONFIG, unique_bus

NODE = 9


@pytest.fixture()
def remote():
    cfg = config.load(RIG_CONFIG, ["rig.rate_hz=50", "rig.drive=cia402", f"rig.cia402.node_id={NODE}"])
    bus_name = unique_bus()
    with open_bus(bus_name, filters=None) as plant_bus, open_bus(bus_name, filters=None) as bus:
        plant = PlantNode(cfg, plant_bus, mode="realtime")
        # the master listens before the drive starts: its boot-up message comes first thing
        network = canopen.Network(bus)
        network.notifier = notifier = can.Notifier(bus, network.listeners, 0.02)
        node = network.add_node(NODE, str(O.shipped_eds()))
        node.sdo.RESPONSE_TIMEOUT = 2.0
        node.booted = threading.Event()
        node.nmt.add_heartbeat_callback(lambda state: state == 0 and node.booted.set())
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        try:
            yield node, network, plant
        finally:
            notifier.stop()
            plant.stop()
            thread.join(5.0)


def test_sdo_pdo_and_nmt_with_canopen_master_objects(remote):
    node, network, plant = remote
    assert node.booted.wait(5.0)  # the boot-up message, then PRE-OPERATIONAL
    assert node.sdo[0x1000].raw == 0x00020192
    assert node.sdo[0x6502].raw & 1 << 9
    with pytest.raises(SdoAbortedError):
        node.sdo[0x6041].raw = 0  # read-only
    with pytest.raises(SdoAbortedError):
        node.sdo[0x6060].raw = 1  # profile position: not supported
    node.sdo[0x6060].raw = 10
    assert node.sdo[0x6061].raw == 10
    assert node.sdo[0x6041].raw & 0x4F == 0x40  # SWITCH ON DISABLED
    node.sdo[0x6040].raw = 0x06
    assert node.sdo[0x6041].raw & 0x6F == 0x21  # READY TO SWITCH ON
    node.sdo[0x6040].raw = 0x07
    assert node.sdo[0x6041].raw & 0x6F == 0x23  # SWITCHED ON
    node.sdo[0x6040].raw = 0x00
    assert node.sdo[0x6041].raw & 0x4F == 0x40  # disable voltage: back
    # PDO configuration as a tool does it: read, change, save; the drive honours the map
    node.tpdo.read()
    tpdo = node.tpdo[1]
    tpdo.clear()
    tpdo.add_variable(0x6041)
    tpdo.add_variable(0x6064)
    tpdo.trans_type = 1
    tpdo.enabled = True
    tpdo.save()
    node.rpdo.read()
    rpdo = node.rpdo[1]
    rpdo.clear()
    rpdo.add_variable(0x6040)
    rpdo.trans_type = 1
    rpdo.enabled = True
    rpdo.save()
    assert node.sdo[0x1A00][0].raw == 2 and node.sdo[0x1A00][1].raw == 0x60410010
    node.sdo[0x1006].raw = 20000
    node.sdo[0x1017].raw = 100
    node.nmt.state = "OPERATIONAL"
    for _ in range(2):  # the first may have left before the command
        node.nmt.wait_for_heartbeat(2.0)
    assert node.nmt.state == "OPERATIONAL"
    # SYNC → TPDO1 with exactly the mapped objects (6 bytes); RPDO1 → controlword at the next SYNC
    rpdo["Controlword"].raw = 0x06
    rpdo.transmit()
    for _ in range(2):
        network.sync.transmit()
        tpdo.wait_for_reception(2.0)
    assert len(tpdo.data) == 6
    assert tpdo["Statusword"].raw & 0x6F == 0x21
    assert tpdo["Position actual value"].raw == round(plant.drive.sim.position_m * 1e6)
    node.nmt.state = "STOPPED"
    for _ in range(2):
        node.nmt.wait_for_heartbeat(2.0)
    assert node.nmt.state == "STOPPED"
    network.sync.transmit()  # no PDOs outside OPERATIONAL
    assert tpdo.wait_for_reception(0.3) is None
