"""End-to-end protection in the manner of AUTOSAR E2E profile 2, and frame classification.

Layout of a protected frame of ``n`` bytes::

    byte 0        CRC-8H2F over bytes 1..n-1, then the data ID
    byte 1 [3:0]  alive counter 0..15, +1 per frame sent, 15 wraps to 0
    byte 1 [7:4]  frame flags
    bytes 2..n-1  payload

CRC-8H2F (the "CRC-8/AUTOSAR" of the CRC catalogue): polynomial 0x2F, initial value
0xFF, final XOR 0xFF, not reflected; check value CRC("123456789") = 0xDF.  As in
profile 2, the data ID is one of sixteen per frame, picked by the counter, and is
appended after the data (it is never sent).  With distinct data IDs for every
(frame, counter) pair a frame sent on the wrong ID, or a counter that does not match
its CRC, always fails the check: one differing byte never leaves an 8-bit CRC equal.

Receivers classify each frame (:class:`FrameStatus`); only ``USABLE`` frames may feed
a controller, a drive or a watchdog.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from enum import IntEnum

CRC8H2F_POLY = 0x2F
CRC8H2F_INIT = 0xFF
CRC8H2F_XOR_OUT = 0xFF
COUNTER_MODULUS = 16


def _crc_table(poly: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


#: Byte-at-a-time table: ``crc = TABLE[crc ^ byte]`` per data byte.
CRC8H2F_TABLE = _crc_table(CRC8H2F_POLY)
#: Two bytes at a time: ``crc = TABLE16[(crc << 8) ^ (b0 << 8 | b1)]`` (the same CRC, half
#: the Python-level steps; it is what keeps a checked decode well under a microsecond).
CRC8H2F_TABLE16 = tuple(CRC8H2F_TABLE[CRC8H2F_TABLE[i >> 8] ^ (i & 0xFF)] for i in range(1 << 16))
# Bytes 1..7 of an 8-byte frame as big-endian words, the last byte left for the data ID
# (typed here: struct's unpack returns tuple[Any, ...]).
_Words = Callable[[bytes | bytearray], tuple[int, int, int, int]]
_frame_words: _Words = struct.Struct(">xHHHB").unpack
_body_words: _Words = struct.Struct(">HHHB").unpack
_BYTE = tuple(bytes((value,)) for value in range(256))


def crc8h2f(data: bytes) -> int:
    """CRC-8H2F of ``data`` (init 0xFF, final XOR 0xFF)."""
    table = CRC8H2F_TABLE
    crc = CRC8H2F_INIT
    for byte in data:
        crc = table[crc ^ byte]
    return crc ^ CRC8H2F_XOR_OUT


def profile2_crc(frame: bytes, data_id: int) -> int:
    """Profile-2 CRC of a whole frame: CRC-8H2F over ``frame[1:]`` followed by ``data_id``."""
    table = CRC8H2F_TABLE
    crc = CRC8H2F_INIT
    for byte in frame[1:]:
        crc = table[crc ^ byte]
    return table[crc ^ data_id] ^ CRC8H2F_XOR_OUT


def _crc8_frame(frame: bytes, data_id: int) -> int:
    """:func:`profile2_crc` of an 8-byte frame, two bytes per table step."""
    table = CRC8H2F_TABLE16
    w12, w34, w56, b7 = _frame_words(frame)
    crc = table[0xFF00 ^ w12]
    crc = table[(crc << 8) ^ w34]
    crc = table[(crc << 8) ^ w56]
    return table[(crc << 8) ^ (b7 << 8) ^ data_id] ^ CRC8H2F_XOR_OUT


class FrameStatus(IntEnum):
    """What a receiver makes of one frame (numbering shared with the C code)."""

    OK = 0  #: CRC valid, counter advanced by one (or first frame since reset)
    REPEATED = 1  #: CRC valid, same counter as the last accepted frame: stale, discard
    WRONG_SEQUENCE = 2  #: CRC valid, counter jumped: frames were lost; values are current
    WRONG_CRC = 3  #: CRC mismatch: corrupted, masqueraded or wrong data ID; discard
    WRONG_DLC = 4  #: length differs from the frame's fixed DLC; discard
    UNKNOWN_ID = 5  #: not a frame of this protocol; discard
    OUT_OF_RANGE = 6  #: authentic, but a value lies outside its valid range


#: Statuses whose values a receiver may act on.
USABLE = frozenset({FrameStatus.OK, FrameStatus.WRONG_SEQUENCE})


class SequenceChecker:
    """Classify a sequence number (alive counter, SYNC cycle, heartbeat counter).

    The step :math:`\\delta = (c - c_\\text{last}) \\bmod M` gives ``OK`` for
    :math:`\\delta = 1`, ``REPEATED`` for :math:`\\delta = 0` and ``WRONG_SEQUENCE``
    otherwise, counting :math:`\\delta - 1` lost frames.  The first value after
    :meth:`reset` is ``OK``.  A gap of ``M`` or more frames aliases; receivers' timeouts
    (a few cycles, far fewer than 16) catch those first.
    """

    __slots__ = ("modulus", "last", "lost", "repeated", "jumps")

    def __init__(self, modulus: int) -> None:
        self.modulus = modulus
        self.reset()

    def reset(self) -> None:
        """Forget the history: the next value is accepted as ``OK``."""
        self.last: int | None = None
        self.lost = 0  #: frames missed, summed over all jumps
        self.repeated = 0
        self.jumps = 0

    def check(self, value: int) -> FrameStatus:
        last = self.last
        if last is None:
            self.last = value
            return FrameStatus.OK
        delta = (value - last) % self.modulus
        if delta == 1:
            self.last = value
            return FrameStatus.OK
        if delta == 0:
            self.repeated += 1
            return FrameStatus.REPEATED
        self.last = value
        self.lost += delta - 1
        self.jumps += 1
        return FrameStatus.WRONG_SEQUENCE


class E2EChecker(SequenceChecker):
    """Receiver side of one protected frame stream: CRC first, then the alive counter.

    Parameters
    ----------
    data_ids
        The frame's sixteen profile-2 data IDs, indexed by counter.
    """

    __slots__ = ("data_ids", "wrong_crc")

    def __init__(self, data_ids: tuple[int, ...]) -> None:
        if len(data_ids) != COUNTER_MODULUS:
            raise ValueError("profile 2 needs 16 data IDs")
        self.data_ids = data_ids
        super().__init__(COUNTER_MODULUS)

    def reset(self) -> None:
        super().reset()
        self.wrong_crc = 0

    def check_frame(self, frame: bytes | bytearray) -> FrameStatus:
        """Classify an 8-byte ``frame`` (DLC already checked) and advance the counter state."""
        counter = frame[1] & 0x0F
        # _crc8_frame, inlined (a Python call costs as much as the CRC itself).
        table = CRC8H2F_TABLE16
        w12, w34, w56, b7 = _frame_words(frame)
        crc = table[(table[(table[0xFF00 ^ w12] << 8) ^ w34] << 8) ^ w56]
        if table[(crc << 8) ^ (b7 << 8) ^ self.data_ids[counter]] ^ CRC8H2F_XOR_OUT != frame[0]:
            self.wrong_crc += 1
            return FrameStatus.WRONG_CRC
        # SequenceChecker.check, inlined: this runs for every frame of the loop.
        last = self.last
        self.last = counter
        if last is None:
            return FrameStatus.OK
        delta = (counter - last) & 0x0F
        if delta == 1:
            return FrameStatus.OK
        if delta == 0:
            self.repeated += 1
            return FrameStatus.REPEATED
        self.lost += delta - 1
        self.jumps += 1
        return FrameStatus.WRONG_SEQUENCE


class E2EProtector:
    """Sender side of one protected frame stream: the alive counter and the CRC.

    Usage per frame: ``c = p.next_counter()``, pack bytes 1..n-1 with ``c`` in the low
    nibble of byte 1, then ``p.seal(body, c)``.
    """

    __slots__ = ("data_ids", "counter")

    def __init__(self, data_ids: tuple[int, ...]) -> None:
        if len(data_ids) != COUNTER_MODULUS:
            raise ValueError("profile 2 needs 16 data IDs")
        self.data_ids = data_ids
        self.counter = 0  #: counter of the next frame

    def next_counter(self, cycle: int | None = None) -> int:
        """The counter for the next frame: +1 per frame, or ``cycle`` mod 16 for a frame
        that answers SYNC ``cycle`` (+1 per SYNC answered: still a valid alive counter)."""
        counter = self.counter if cycle is None else cycle & 0x0F
        self.counter = (counter + 1) & 0x0F
        return counter

    def seal(self, body: bytes, counter: int) -> bytes:
        """Prefix ``body`` (bytes 1..7 of an 8-byte frame) with its profile-2 CRC."""
        table = CRC8H2F_TABLE16
        w12, w34, w56, b7 = _body_words(body)
        crc = table[(table[(table[0xFF00 ^ w12] << 8) ^ w34] << 8) ^ w56]
        return _BYTE[table[(crc << 8) ^ (b7 << 8) ^ self.data_ids[counter]] ^ CRC8H2F_XOR_OUT] + body
