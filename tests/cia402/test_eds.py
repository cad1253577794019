"""The shipped EDS: loads with canopen.import_od, has the objects a CST master needs."""

from pathlib import Path

import canopen
from canopen.objectdictionary import INTEGER8, INTEGER16, INTEGER32, UNSIGNED16, UNSIGNED32

from beamrig.cia402 import objects as O

ROOT = Path(__file__).resolve().parents[2]
EDS = ROOT / "firmware-protocol" / "cia402" / "beamrig-sim-drive.eds"


def test_the_package_copy_is_the_firmware_protocol_file():
    assert O.shipped_eds().read_bytes() == EDS.read_bytes()


def test_eds_loads_with_import_od_and_has_the_cst_objects():
    od = canopen.import_od(str(EDS), 5)
    types = {O.DEVICE_TYPE: UNSIGNED32, O.CONTROLWORD: UNSIGNED16, O.STATUSWORD: UNSIGNED16,
             O.MODES_OF_OPERATION: INTEGER8, O.MODES_DISPLAY: INTEGER8, O.POSITION_ACTUAL: INTEGER32,
             O.VELOCITY_ACTUAL: INTEGER32, O.TARGET_TORQUE: INTEGER16, O.TORQUE_ACTUAL: INTEGER16,
             O.MAX_TORQUE: UNSIGNED16, O.RATED_TORQUE: UNSIGNED32, O.MAX_MOTOR_SPEED: UNSIGNED32,
             O.ABORT_CONNECTION: INTEGER16, O.SUPPORTED_MODES: UNSIGNED32, O.CYCLE_PERIOD: UNSIGNED32,
             O.PRODUCER_HEARTBEAT: UNSIGNED16}
    for index, data_type in types.items():
        assert od[index].data_type == data_type, hex(index)
    assert od[O.DEVICE_TYPE].default & 0xFFFF == O.PROFILE_402
    assert od[O.SUPPORTED_MODES].default & O.CST_SUPPORTED_BIT
    for index in (O.CONTROLWORD, O.TARGET_TORQUE, O.STATUSWORD, O.POSITION_ACTUAL,
                  O.VELOCITY_ACTUAL, O.TORQUE_ACTUAL):
        assert od[index].pdo_mappable, hex(index)
    assert not od[O.STATUSWORD].writable and od[O.CONTROLWORD].writable
    # predefined connection set, node ID substituted
    assert od[0x1400][1].default == 0x205 and od[0x1800][1].default == 0x185
    assert od[0x1801][1].default == 0x80000285  # TPDO2 disabled until the master maps it
    assert od[0x1014].default == 0x85
    assert od[O.CONSUMER_HEARTBEAT][1].data_type == UNSIGNED32
    assert od[O.INTERPOLATION_PERIOD][2].data_type == INTEGER8
