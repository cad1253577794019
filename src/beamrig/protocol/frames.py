"""The beamrig CAN protocol as data: nodes, frame IDs, byte layouts, SI scaling.

This table is the one description the codec (:mod:`beamrig.protocol.codec`), the DBC
(``firmware-protocol/beamrig.dbc``, generated from it) and ``PROTOCOL.md`` share;
``tests/protocol`` checks that they agree.  Classic CAN, 11-bit IDs, 1 Mbit/s; all
multi-byte signals are little-endian (Intel, DBC ``@1``).  Bit positions count from
bit 0 of byte 0.

Safety-relevant frames carry AUTOSAR E2E profile 2 protection: byte 0 is the CRC,
the low nibble of byte 1 the alive counter (see :mod:`beamrig.protocol.e2e`).  The
high nibble of byte 1 holds per-frame flags.  Bits not covered by a signal are
reserved: senders write 0, receivers ignore them (they are CRC-covered all the same).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Literal

#: Bumped whenever a layout, scaling or ID changes incompatibly (heartbeat byte 1).
PROTOCOL_VERSION = 1
#: Nominal bit rate of the rig's bus.
BITRATE = 1_000_000

# --------------------------------------------------------------------- nodes and enums


class Node(IntEnum):
    """Node IDs: the low nibble of the per-node frame IDs (EMCY, heartbeat)."""

    CONTROLLER = 1
    DRIVE = 2
    TIP_SENSOR = 3


class FrameKind(IntEnum):
    UNKNOWN = 0
    ESTOP = 1
    SYNC = 2
    EMCY = 3
    TIP_SENSOR = 4
    TIP_RATE = 5
    BASE_ENCODER = 6
    FORCE_COMMAND = 7
    DRIVE_STATUS = 8
    DRIVE_CONTROL = 9
    HEARTBEAT = 10


class DriveState(IntEnum):
    DISABLED = 0
    ENABLED = 1
    FAULT = 2


class DriveRequest(IntEnum):
    ENABLE = 1
    DISABLE = 2
    CLEAR_FAULT = 3


class NmtState(IntEnum):
    """Heartbeat node states, numbered as CANopen NMT states so CANopen tools read them."""

    BOOT_UP = 0x00
    STOPPED = 0x04
    OPERATIONAL = 0x05
    PRE_OPERATIONAL = 0x7F


class FaultCode(IntEnum):
    """One fault namespace for every node (drive status, EMCY, e-stop reason)."""

    NONE = 0
    COMMAND_TIMEOUT = 1  #: drive: no usable force command for COMMAND_TIMEOUT_CYCLES
    COMMAND_OUT_OF_RANGE = 2  #: drive: CRC-valid command outside the wire range
    EMERGENCY_STOP = 3  #: any: e-stop frame seen or button pressed
    HEARTBEAT_LOST = 4  #: any: a consumed heartbeat missing for HEARTBEAT_TIMEOUT_S
    TRAVEL_LIMIT = 5  #: drive/controller: base outside its soft travel limits
    OVERCURRENT = 6  #: drive hardware
    OVERTEMPERATURE = 7  #: drive hardware
    SENSOR_TIMEOUT = 8  #: controller: no usable tip/encoder frame for SENSOR_TIMEOUT_CYCLES
    SENSOR_FAILURE = 9  #: sensor node: cannot measure
    NON_FINITE_STATE = 10  #: controller: NaN/inf in the observer state
    DRIVE_FAULT = 11  #: controller: the drive reported FAULT or stopped reporting
    ENABLE_REJECTED = 12  #: drive (EMCY warning only): ENABLE refused, detail = reason
    INTERNAL = 13  #: any: software error
    SYNC_TIMEOUT = 14  #: drive: ENABLED and no SYNC for COMMAND_TIMEOUT_CYCLES
    DUPLICATE_NODE = 15  #: controller: a second node answers SYNC (repeated/conflicting frames)
    PERIOD_MISMATCH = 16  #: lockstep plant: SYNC period differs from its model step, detail = SYNC µs
    SECOND_MASTER = 17  #: controller/drive: SYNC, FORCE_COMMAND or DRIVE_CONTROL from another master
    DRIVE_DISABLED = 18  #: controller: RUNNING and the drive not ENABLED for the status timeout


class Severity(IntEnum):
    """EMCY byte 1, as CANopen's 'error reset' frame: a fault is raised and cleared."""

    CLEARED = 0
    WARNING = 1
    FAULT = 2


# ----------------------------------------------------------------- timing constants
# Counted in cycles of the SYNC period T, but measured by each node on its own clock
# (a node must time out even when SYNC stops).

COMMAND_TIMEOUT_CYCLES = 3  #: drive: ENABLED → FAULT after 3·T without a usable command
ARM_CYCLES = 10  #: drive: consecutive usable zero-force commands needed before ENABLE
SENSOR_TIMEOUT_CYCLES = 5  #: controller: K cycles without usable tip or encoder → fault
STATUS_TIMEOUT_CYCLES = 5  #: controller: cycles without usable drive status → fault
#: No cycle-counted timeout is shorter than this: a controller on a general-purpose
#: (non-RT) kernel stalls for milliseconds now and then (measured up to 2–9 ms on a
#: loaded 2-core host), and a 3 ms watchdog would trip on scheduling noise, not on a
#: dead peer.  At 1 kHz the command timeout is therefore 20 ms, at 100 Hz 30 ms.
TIMEOUT_FLOOR_S = 0.020


def timeout_s(cycles: int, period_s: float) -> float:
    """A cycle-counted timeout in seconds: max(cycles·T, TIMEOUT_FLOOR_S)."""
    return max(cycles * period_s, TIMEOUT_FLOOR_S)


def timeout_cycles(cycles: int, period_s: float) -> int:
    """:func:`timeout_s` in whole cycles of ``period_s`` (rounded up), for cycle counters."""
    return max(cycles, math.ceil(timeout_s(cycles, period_s) / period_s - 1e-9))


CONTROL_RETRY_CYCLES = 10  #: controller: resend a DRIVE_CONTROL request each cycle, at most this often
HEARTBEAT_PERIOD_S = 0.100
HEARTBEAT_TIMEOUT_S = 0.250
ESTOP_REPEAT_S = 0.010  #: an asserted e-stop is resent this often
ESTOP_CLEAR_S = 0.100  #: CLEAR_FAULT after an e-stop needs this long without e-stop frames
#: Deadlines inside one cycle (PROTOCOL.md §5), fractions of T after SYNC is queued.
COLLECT_DEADLINE = 0.6  #: controller stops waiting for this cycle's measurements (rig.collect_window)
COMMAND_DEADLINE = 0.7  #: controller has queued FORCE_COMMAND (later: counted as a late command)


# --------------------------------------------------------------------- table types

Rule = Literal["saturate", "reject", "wrap", "flag"]


@dataclass(frozen=True)
class Signal:
    """One field of a frame.

    ``minimum``/``maximum`` bound the *valid* physical range (SI).  ``rule`` says
    what the sender's encoder does with a value outside it: ``saturate`` (clamp to
    the range and set the signal's ``*_saturated`` flag), ``reject`` (raise
    :class:`~beamrig.errors.ProtocolError`) or ``wrap`` (counters: modulo the
    raw width).  Flags are 1-bit signals with rule ``flag``.  The decoder flags any
    received raw value outside ``[minimum, maximum]`` as ``OUT_OF_RANGE``.
    """

    name: str
    start: int
    length: int
    signed: bool = False
    scale: float = 1.0
    minimum: float | None = None
    maximum: float | None = None
    unit: str = ""
    rule: Rule = "reject"
    choices: type[IntEnum] | None = None
    comment: str = ""

    @property
    def raw_minimum(self) -> int:
        if self.minimum is None:
            return -(1 << (self.length - 1)) if self.signed else 0
        return round(self.minimum / self.scale)

    @property
    def raw_maximum(self) -> int:
        if self.maximum is None:
            return (1 << (self.length - 1)) - 1 if self.signed else (1 << self.length) - 1
        return round(self.maximum / self.scale)

    @property
    def physical_minimum(self) -> float:
        return self.raw_minimum * self.scale

    @property
    def physical_maximum(self) -> float:
        return self.raw_maximum * self.scale


@dataclass(frozen=True)
class Frame:
    """One CAN frame: ID, fixed DLC, sender, receivers, period and payload signals.

    ``e2e_index`` is None for unprotected frames; for protected ones it fixes the
    sixteen profile-2 data IDs ``16·e2e_index + counter`` (distinct across all frames).
    ``signals`` lists the payload only; CRC and counter are implied by ``e2e_index``.
    """

    kind: FrameKind
    name: str
    can_id: int
    dlc: int
    sender: Node | None  #: None: any node may send it
    receivers: tuple[Node, ...]
    period: Literal["cycle", "event", "heartbeat"]
    signals: tuple[Signal, ...]
    e2e_index: int | None = None
    comment: str = ""

    @property
    def protected(self) -> bool:
        return self.e2e_index is not None

    @property
    def data_ids(self) -> tuple[int, ...]:
        if self.e2e_index is None:
            return ()
        return tuple(16 * self.e2e_index + counter for counter in range(16))


# --------------------------------------------------------------------- signal helpers

def _length(name: str, start: int, limit_m: float, comment: str) -> Signal:
    return Signal(name, start, 24, True, 1e-6, -limit_m, limit_m, "m", "saturate", comment=comment)


def _velocity(name: str, start: int, limit: float, comment: str) -> Signal:
    return Signal(name, start, 24, True, 1e-6, -limit, limit, "m/s", "saturate", comment=comment)


def _flag(name: str, bit: int, comment: str) -> Signal:
    return Signal(name, bit, 1, minimum=0, maximum=1, rule="flag", comment=comment)


def _enum(name: str, start: int, choices: type[IntEnum], comment: str) -> Signal:
    values = [int(c) for c in choices]
    return Signal(name, start, 8, minimum=min(values), maximum=max(values), choices=choices,
                  comment=comment)


#: Wire range of every force (command and applied): ±10 kN at 1 mN.
FORCE_LIMIT_N = 10_000.0
LENGTH_LIMIT_M = 8.0  #: w(0) and W: ±8 m at 1 µm (int24 holds ±8.388607 m)
VELOCITY_LIMIT_MPS = 8.0  #: w_t(0) and W_t: ±8 m/s at 1 µm/s
ANGLE_LIMIT_RAD = round(math.pi / 2, 6)  #: φ(0): ±π/2 at 1 µrad


def _force(name: str, comment: str) -> Signal:
    return Signal(name, 32, 32, True, 1e-3, -FORCE_LIMIT_N, FORCE_LIMIT_N, "N", "reject",
                  comment=comment)


ESTOP = Frame(
    FrameKind.ESTOP, "ESTOP", 0x001, 2, None, (Node.CONTROLLER, Node.DRIVE, Node.TIP_SENSOR),
    "event",
    (Signal("source", 0, 8, minimum=1, maximum=15, comment="node ID of the sender"),
     _enum("reason", 8, FaultCode, "why the stop was asserted")),
    comment="Emergency stop. Acted on by ID alone: any DLC, any payload stops the drive.",
)

SYNC = Frame(
    FrameKind.SYNC, "SYNC", 0x010, 6, Node.CONTROLLER, (Node.DRIVE, Node.TIP_SENSOR), "cycle",
    (Signal("cycle", 0, 32, rule="wrap", comment="cycle counter, +1 per SYNC, wraps at 2^32"),
     Signal("period_us", 32, 16, unit="us", minimum=1, maximum=65535,
            comment="cycle period T in microseconds")),
    comment="Starts a cycle: sensor and drive sample on its reception.",
)

TIP_SENSOR = Frame(
    FrameKind.TIP_SENSOR, "TIP_SENSOR", 0x100, 8, Node.TIP_SENSOR, (Node.CONTROLLER,), "cycle",
    (_length("tip_displacement", 16, LENGTH_LIMIT_M, "w(0): tip displacement"),
     Signal("tip_rotation", 40, 24, True, 1e-6, -ANGLE_LIMIT_RAD, ANGLE_LIMIT_RAD, "rad",
            "saturate", comment="phi(0): tip cross-section rotation"),
     _flag("tip_displacement_saturated", 12, "tip_displacement clamped at its range"),
     _flag("tip_rotation_saturated", 13, "tip_rotation clamped at its range")),
    e2e_index=1, comment="Tip measurement sampled at SYNC reception.",
)

TIP_RATE = Frame(
    FrameKind.TIP_RATE, "TIP_RATE", 0x101, 8, Node.TIP_SENSOR, (Node.CONTROLLER,), "cycle",
    (_velocity("tip_velocity", 16, VELOCITY_LIMIT_MPS, "w_t(0): tip velocity"),
     _flag("tip_velocity_saturated", 12, "tip_velocity clamped at its range")),
    e2e_index=2, comment="Optional: only sent by a sensor that measures tip velocity.",
)

BASE_ENCODER = Frame(
    FrameKind.BASE_ENCODER, "BASE_ENCODER", 0x110, 8, Node.DRIVE, (Node.CONTROLLER,), "cycle",
    (_length("base_position", 16, LENGTH_LIMIT_M, "W: stage position"),
     _velocity("base_velocity", 40, VELOCITY_LIMIT_MPS, "W_t: stage velocity"),
     _flag("base_position_saturated", 12, "base_position clamped at its range"),
     _flag("base_velocity_saturated", 13, "base_velocity clamped at its range")),
    e2e_index=3, comment="Stage encoder sampled at SYNC reception.",
)

FORCE_COMMAND = Frame(
    FrameKind.FORCE_COMMAND, "FORCE_COMMAND", 0x120, 8, Node.CONTROLLER, (Node.DRIVE,), "cycle",
    (Signal("force", 16, 32, True, 1e-3, -FORCE_LIMIT_N, FORCE_LIMIT_N, "N", "reject",
            comment="U: commanded stage force"),
     Signal("cycle", 48, 16, rule="wrap",
            comment="low 16 bits of the SYNC cycle this command answers")),
    e2e_index=4, comment="The only frame that feeds the drive's command watchdog.",
)

DRIVE_STATUS = Frame(
    FrameKind.DRIVE_STATUS, "DRIVE_STATUS", 0x130, 8, Node.DRIVE, (Node.CONTROLLER,), "cycle",
    (_enum("state", 16, DriveState, "drive state"),
     _enum("fault", 24, FaultCode, "active fault (NONE unless state is FAULT)"),
     _force("applied_force", "force being applied when SYNC arrived"),
     _flag("limited", 12, "applied force clamped at the drive's own force limit"),
     _flag("armed", 13, "ARM_CYCLES zero commands seen: ENABLE would be accepted")),
    e2e_index=5, comment="Sent once per cycle after BASE_ENCODER.",
)

DRIVE_CONTROL = Frame(
    FrameKind.DRIVE_CONTROL, "DRIVE_CONTROL", 0x140, 8, Node.CONTROLLER, (Node.DRIVE,), "event",
    (_enum("request", 16, DriveRequest, "state change requested of the drive"),),
    e2e_index=6,
    comment="Sent on a state change, repeated each cycle until DRIVE_STATUS confirms.",
)


def _emcy(node: Node) -> Frame:
    return Frame(
        FrameKind.EMCY, f"EMCY_{node.name}", 0x080 + node, 8, node,
        tuple(n for n in Node if n is not node), "event",
        (_enum("fault", 0, FaultCode, "fault code"),
         _enum("severity", 8, Severity, "raised, warning or cleared"),
         Signal("detail", 16, 16, comment="fault-specific detail"),
         Signal("cycle", 32, 32, rule="wrap", comment="SYNC cycle at which it happened")),
        comment="Error/EMCY: sent once when a fault is raised or cleared (not E2E protected: "
                "the sender has already acted).",
    )


def _heartbeat(node: Node) -> Frame:
    return Frame(
        FrameKind.HEARTBEAT, f"HEARTBEAT_{node.name}", 0x700 + node, 3, node,
        tuple(n for n in Node if n is not node), "heartbeat",
        (_enum("state", 0, NmtState, "node state (CANopen NMT numbering)"),
         Signal("protocol_version", 8, 8, minimum=1, maximum=255,
                comment="PROTOCOL_VERSION the node speaks"),
         Signal("counter", 16, 8, rule="wrap", comment="+1 per heartbeat, wraps at 256")),
        comment="Liveness every HEARTBEAT_PERIOD_S; consumers time out after HEARTBEAT_TIMEOUT_S.",
    )


EMCY = {node: _emcy(node) for node in Node}
HEARTBEAT = {node: _heartbeat(node) for node in Node}

FRAMES: tuple[Frame, ...] = (
    ESTOP, SYNC, *EMCY.values(), TIP_SENSOR, TIP_RATE, BASE_ENCODER, FORCE_COMMAND,
    DRIVE_STATUS, DRIVE_CONTROL, *HEARTBEAT.values(),
)
BY_ID: dict[int, Frame] = {frame.can_id: frame for frame in FRAMES}
assert len(BY_ID) == len(FRAMES), "duplicate CAN ID in the frame table"

#: ID ranges reserved for future frames (inclusive), by purpose.
RESERVED_RANGES: tuple[tuple[int, int, str], ...] = (
    (0x000, 0x000, "never used (CANopen NMT; avoids confusion on mixed buses)"),
    (0x002, 0x00F, "future safety frames above SYNC"),
    (0x011, 0x07F, "future high-priority cyclic frames"),
    (0x080, 0x080, "never used (EMCY of node 0)"),
    (0x084, 0x08F, "EMCY of future nodes 4..15"),
    (0x102, 0x10F, "tip-sensor extensions"),
    (0x111, 0x11F, "encoder extensions"),
    (0x121, 0x12F, "command extensions"),
    (0x131, 0x13F, "drive-status extensions"),
    (0x141, 0x1FF, "future controller requests"),
    (0x200, 0x6FF, "diagnostics and tooling (lower priority than any cycle frame)"),
    (0x704, 0x70F, "heartbeat of future nodes 4..15"),
    (0x710, 0x7FF, "not used"),
)


def consumed_ids(node: Node) -> tuple[int, ...]:
    """IDs ``node`` receives, per the table's receivers (for bus filters)."""
    return tuple(sorted(f.can_id for f in FRAMES if node in f.receivers))


# --------------------------------------------------------------------- bus load

def wire_bits(dlc: int, *, worst_case: bool = True) -> int:
    r"""Bits one classic standard-ID frame occupies, interframe space included.

    Without stuffing a frame is :math:`47 + 8n` bits; in the worst case the
    :math:`34 + 8n - 1` stuffable bits gain :math:`\lfloor (33 + 8n)/4 \rfloor` stuff bits
    (Davis et al., 2007), so an 8-byte frame takes 111–135 bits.
    """
    bits = 47 + 8 * dlc
    return bits + (33 + 8 * dlc) // 4 if worst_case else bits


#: Frames on the wire in every cycle (TIP_RATE only with a tip-velocity sensor).
CYCLE_FRAMES = (SYNC, TIP_SENSOR, BASE_ENCODER, FORCE_COMMAND, DRIVE_STATUS)


def cycle_wire_time_s(period_s: float = 1e-3, *, bitrate: int = BITRATE, with_tip_rate: bool = False,
                      worst_case: bool = True) -> float:
    """Bus time one control cycle needs, heartbeats of all nodes amortised over the period."""
    frames = CYCLE_FRAMES + ((TIP_RATE,) if with_tip_rate else ())
    bits = sum(wire_bits(f.dlc, worst_case=worst_case) for f in frames)
    heartbeat_bits = sum(wire_bits(f.dlc, worst_case=worst_case) for f in HEARTBEAT.values())
    return (bits + heartbeat_bits * period_s / HEARTBEAT_PERIOD_S) / bitrate
