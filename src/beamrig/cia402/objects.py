"""CiA 301 / 402 objects beamrig uses, their units, and the identifiers on a mixed bus.

Units (a stage in cyclic synchronous torque mode; with a linear motor the "torque" objects
are forces, with a rotary one on a screw motor torques: 0x6402, ``rig.cia402.motor``):

* 0x6076 motor rated torque: mN (a linear motor's rated force) or mN·m (a rotary motor's,
  converted with ``feed_m_per_rev`` and ``gear_ratio``: :func:`beamrig.units.torque_to_force`);
* 0x6071 target torque, 0x6072 max torque, 0x6077 torque actual: per mille of 0x6076,
  so a command is quantised to 0.1 % of the rated force (:func:`permille`);
* 0x6064 position actual: counts (``rig.cia402.counts_per_m``);
* 0x606C velocity actual, 0x6080 max motor speed: velocity units
  (``rig.cia402.velocity_units_per_mps``).

Identifier plan (PROTOCOL.md §11): CANopen SYNC 0x080 and the node's 0x080+n EMCY,
0x180+n / 0x280+n TPDO1/2, 0x200+n RPDO1, 0x580+n / 0x600+n SDO, 0x700+n heartbeat,
beside beamrig's 0x001–0x140 and 0x702–0x703 (the controller's 0x701 is CiA 301's).
Node IDs 1–3 would put the drive's EMCY
and heartbeat on beamrig's (0x081–0x083, 0x701–0x703): :func:`check_node_id` refuses them.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..errors import ConfigError
from ..protocol import frames as F

DEVICE_TYPE = 0x1000
ERROR_REGISTER = 0x1001
COB_ID_SYNC = 0x1005
CYCLE_PERIOD = 0x1006  #: communication cycle period, µs
CONSUMER_HEARTBEAT = 0x1016  #: sub 1: (node << 16) | time in ms
RPDO_COMM_BASE = 0x1400  #: + n − 1: RPDO n communication parameter
RPDO_EVENT_TIMER = 5  #: its sub 5: the RPDO deadline (event timer), ms; 0 = not monitored
PRODUCER_HEARTBEAT = 0x1017  #: ms
ABORT_CONNECTION = 0x6007
ERROR_CODE = 0x603F
CONTROLWORD = 0x6040
STATUSWORD = 0x6041
QUICK_STOP_OPTION = 0x605A
FAULT_REACTION_OPTION = 0x605E
MODES_OF_OPERATION = 0x6060
MODES_DISPLAY = 0x6061
POSITION_ACTUAL = 0x6064
VELOCITY_ACTUAL = 0x606C
TARGET_TORQUE = 0x6071
MAX_TORQUE = 0x6072
RATED_TORQUE = 0x6076
TORQUE_ACTUAL = 0x6077
MAX_MOTOR_SPEED = 0x6080
INTERPOLATION_PERIOD = 0x60C2  #: sub 1 value, sub 2 index (10^index s)
SUPPORTED_MODES = 0x6502
MOTOR_TYPE = 0x6402
GEAR_RATIO = 0x6091  #: sub 1 motor revolutions, sub 2 shaft revolutions
FEED_CONSTANT = 0x6092  #: sub 1 feed (position units), sub 2 shaft revolutions

PROFILE_402 = 402  #: 0x1000 low 16 bits of a drive
MODE_CST = 10  #: 0x6060 cyclic synchronous torque
CST_SUPPORTED_BIT = 1 << 9  #: 0x6502 bit 9
HOMING_METHOD = 0x6098  #: the homing method (CiA 402-2: 35/37 = the current position is home)
MODE_HOMING = 6  #: 0x6060 homing mode
HOMING_SUPPORTED_BIT = 1 << 5  #: 0x6502 bit 5
HOMING_START = 1 << 4  #: controlword bit 4 in homing mode: a rising edge starts the homing
HOMING_ATTAINED, HOMING_ERROR = 1 << 12, 1 << 13  #: statusword bits in homing mode (bit 10: target reached)
TARGET_REACHED = 1 << 10
#: 0x6007 option codes (CiA 402): what the drive does on a lost connection (the controller's
#: heartbeat, the RPDO deadline)
ABORT_CODES = {"fault": 1, "disable_voltage": 2, "quick_stop": 3}
#: 0x605A: quick stop ramp, then SWITCH ON DISABLED (0–4 end disabled; 5–8 would hold the
#: drive in QUICK STOP ACTIVE, powered)
QUICK_STOP_THEN_DISABLED = 2
#: 0x605E: fault reaction "disable drive function": torque off at once, as beamrig's native
#: drive does in FAULT (PROTOCOL.md §7)
FAULT_REACTION_TORQUE_OFF = 0
#: SDO abort codes of an object or sub-index the drive does not have (CiA 301)
ABSENT_ABORT_CODES = (0x06020000, 0x06090011)

SYNC_ID = 0x080
NMT_ID = 0x000
NMT_STOP = 0x02  #: NMT command specifier: Stop (the node leaves OPERATIONAL)
EMCY_BASE, TPDO1_BASE, TPDO2_BASE, RPDO1_BASE = 0x080, 0x180, 0x280, 0x200
SDO_TX_BASE, SDO_RX_BASE, HEARTBEAT_BASE = 0x580, 0x600, 0x700
#: The controller is CANopen node 1 too: with a CiA 402 drive it sends the CiA 301
#: heartbeat (DLC 1, its NMT state) on 0x701, which the drive's consumer (0x1016) watches.
CONTROLLER_NODE = int(F.Node.CONTROLLER)
CONTROLLER_HEARTBEAT = HEARTBEAT_BASE + CONTROLLER_NODE
#: Heartbeat producer period of both sides (the beamrig HEARTBEAT period).
HEARTBEAT_PERIOD_MS = round(F.HEARTBEAT_PERIOD_S * 1000)

#: EMCY error codes the simulated drive raises (CiA 301/402 generic codes).
EMCY_HEARTBEAT = 0x8130  #: life guard / heartbeat error
EMCY_TRAVEL = 0x7300  #: sensor (here: the stage's soft travel limit)
EMCY_INTERNAL = 0x6100  #: internal software
EMCY_SYNC = 0x8700  #: SYNC controller error (periods)
EMCY_COMMUNICATION = 0x8100  #: CiA 301 communication error (here: the drive left OPERATIONAL)
EMCY_RPDO_TIMEOUT = 0x8250  #: RPDO timeout: the deadline (0x1400 sub 5) passed (CANopenNode's code)
EMCY_ESTOP = 0xFF01  #: device specific: beamrig's ESTOP frame
EMCY_SECOND_MASTER = 0xFF02  #: device specific: two SYNC or command streams (the simulated drive)
#: CiA 301 communication EMCYs a drive raises because the bus is troubled or the master's
#: frames stopped (CANopenNode: 0x8100 on a SYNC timeout, 1.5 x 0x1006): they name a
#: fault only when nothing else does (the heartbeat 0x8130 and RPDO timeout 0x8250 are
#: the drive's 0x6007 reactions, causes in their own right)
EMCY_BUS_WARNINGS = frozenset((0x8100, 0x8110, 0x8120, 0x8140))
EMCY_DESCRIPTIONS = {0x0000: "error reset or no error", EMCY_HEARTBEAT: "heartbeat error",
                     EMCY_RPDO_TIMEOUT: "RPDO timeout",
                     EMCY_TRAVEL: "travel limit", EMCY_INTERNAL: "internal software",
                     EMCY_SYNC: "SYNC period", EMCY_ESTOP: "e-stop frame", EMCY_SECOND_MASTER: "second master",
                     0x2310: "over-current",
                     0x3210: "DC link over-voltage",
                     0x4310: "drive over-temperature", 0x8100: "communication", 0x5441: "safe torque off",
                     0xFF00: "device specific"}


#: 0x6402 motor types (CiA 402): codes 0x0001–0x7FFF name rotating-machine technologies;
#: none is "linear" (a linear motor of the same technology may report one: rig.cia402.motor),
#: 0x0000 is "non-standard", 0x8000–0xFFFF manufacturer-specific.
MOTOR_TYPE_NAMES = {0x0000: "non-standard motor", 0x0001: "phase modulated DC motor",
                    0x0002: "frequency controlled DC motor", 0x0003: "PM synchronous motor",
                    0x0004: "FC synchronous motor", 0x0005: "switched reluctance motor",
                    0x0006: "wound rotor induction motor", 0x0007: "squirrel cage induction motor",
                    0x0008: "stepper motor", 0x0009: "micro-step stepper motor",
                    0x000A: "sinusoidal PM brushless motor", 0x000B: "trapezoidal PM brushless motor"}


def motor_kind(code: int | None) -> str | None:
    """What 0x6402 says: ``rotary`` for a standard motor code, None when it does not say
    (absent, 0x0000 non-standard, a manufacturer-specific code)."""
    return "rotary" if code is not None and 0x0001 <= code <= 0x7FFF else None


def motor_name(code: int) -> str:
    if code >= 0x8000:
        return "manufacturer-specific"
    return MOTOR_TYPE_NAMES.get(code, "motor type")


def drive_ids(node_id: int) -> dict[str, int]:
    """The identifiers of drive ``node_id`` (and the CANopen broadcast ones)."""
    return {"NMT": NMT_ID, "SYNC": SYNC_ID, "EMCY": EMCY_BASE + node_id,
            "TPDO1": TPDO1_BASE + node_id, "TPDO2": TPDO2_BASE + node_id,
            "RPDO1": RPDO1_BASE + node_id, "SDO_TX": SDO_TX_BASE + node_id,
            "SDO_RX": SDO_RX_BASE + node_id, "HEARTBEAT": HEARTBEAT_BASE + node_id}


def check_node_id(node_id: int, key: str = "node_id") -> None:
    """Refuse a node ID outside 1–127 or one whose identifiers collide with beamrig's."""
    if not 1 <= node_id <= 127:
        raise ConfigError(f"{key}: a CANopen node ID is 1..127, got {node_id}")
    beamrig = {frame.can_id: frame.name for frame in F.FRAMES}
    for name, can_id in drive_ids(node_id).items():
        if name not in ("NMT", "SYNC") and can_id in beamrig:
            raise ConfigError(f"{key}: {node_id} puts the drive's {name} on 0x{can_id:03X}, "
                              f"beamrig's {beamrig[can_id]} (use 4..127)")


def shipped_eds() -> Path:
    """The simulated drive's EDS (package data; the same file as firmware-protocol/cia402/)."""
    return Path(str(resources.files("beamrig").joinpath("cia402").joinpath("beamrig-sim-drive.eds")))


def permille(force_n: float, rated_n: float) -> int:
    """0x6071 for ``force_n``: per mille of the rated force, rounded, in int16."""
    value = round(1000.0 * force_n / rated_n)
    return -32768 if value < -32768 else 32767 if value > 32767 else value
