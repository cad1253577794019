"""The process data of a CST cycle: the mapping the master writes, and its codec.

A PDO carries at most 64 bits, and the four drive values of a cycle take 96, so the
drive sends two TPDOs on every SYNC (transmission type 1):

======  =========  =====================================================  =====
PDO     COB-ID     content (little-endian, in this order)                 bytes
======  =========  =====================================================  =====
RPDO1   0x200+n    0x6040 controlword u16, 0x6071 target torque i16 (‰)   4
TPDO1   0x180+n    0x6041 statusword u16, 0x6077 torque actual i16 (‰),   8
                   0x6064 position actual i32 (counts)
TPDO2   0x280+n    0x606C velocity actual i32 (velocity units)            4
======  =========  =====================================================  =====

TPDO1 completes a cycle for the controller (state and W); TPDO2 follows it.  The master
writes this mapping with canopen's :class:`~canopen.pdo.PdoMap` (:mod:`.master`); the
loop packs and unpacks it with precompiled :class:`struct.Struct` objects (nothing per
cycle but the bytes), which :func:`layout` derives from the same table.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

from . import objects as O

#: (object, bits, struct code) per PDO, in mapping order.
RPDO1 = ((O.CONTROLWORD, 16, "H"), (O.TARGET_TORQUE, 16, "h"))
TPDO1 = ((O.STATUSWORD, 16, "H"), (O.TORQUE_ACTUAL, 16, "h"), (O.POSITION_ACTUAL, 32, "i"))
TPDO2 = ((O.VELOCITY_ACTUAL, 32, "i"),)
TRANSMISSION_SYNC = 1  #: every SYNC


def layout(entries: Sequence[tuple[int, int, str]]) -> struct.Struct:
    """The little-endian struct of a mapping."""
    return struct.Struct("<" + "".join(code for _, _, code in entries))


def mapping_words(entries: Sequence[tuple[int, int, str]]) -> list[int]:
    """The 0x1600/0x1A00 sub-entries: index << 16 | subindex << 8 | bits."""
    return [index << 16 | bits for index, bits, _ in entries]


RPDO1_STRUCT, TPDO1_STRUCT, TPDO2_STRUCT = layout(RPDO1), layout(TPDO1), layout(TPDO2)
pack_rpdo1 = RPDO1_STRUCT.pack  #: (controlword, target torque ‰) → 4 bytes
unpack_tpdo1 = TPDO1_STRUCT.unpack  #: 8 bytes → (statusword, torque ‰, position counts)
unpack_tpdo2 = TPDO2_STRUCT.unpack  #: 4 bytes → (velocity units,)


def cycle_wire_time_s(period_s: float = 1e-3, *, worst_case: bool = True) -> float:
    """Bus time of one CST cycle on a mixed bus at 1 Mbit/s, heartbeats amortised.

    Per cycle: CANopen SYNC (0 bytes), beamrig SYNC, TIP_SENSOR, TPDO1 (8), TPDO2 (4),
    RPDO1 (4); every 100 ms the heartbeats of the controller and the drive (CiA 301's,
    1 byte each) and the tip sensor (beamrig's, 3).
    """
    from ..protocol import frames as F

    dlcs = (0, F.SYNC.dlc, F.TIP_SENSOR.dlc, TPDO1_STRUCT.size, TPDO2_STRUCT.size, RPDO1_STRUCT.size)
    bits = sum(F.wire_bits(dlc, worst_case=worst_case) for dlc in dlcs)
    heartbeat_dlcs = (1, F.HEARTBEAT[F.Node.TIP_SENSOR].dlc, 1)
    heartbeat_bits = sum(F.wire_bits(dlc, worst_case=worst_case) for dlc in heartbeat_dlcs)
    return (bits + heartbeat_bits * period_s / F.HEARTBEAT_PERIOD_S) / F.BITRATE
