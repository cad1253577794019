"""The cycle frames' checked decode as one numba call each: what the controller reads per cycle.

TIP_SENSOR, TIP_RATE, BASE_ENCODER and DRIVE_STATUS arrive every cycle; in CPython
their checked decode (:class:`~beamrig.protocol.codec.Decoder`: DLC, profile-2 CRC,
alive counter, unpack, range) costs ≈ 1.1 µs each on warm caches and ≈ 4 µs after the
loop has slept.  :class:`CycleDecoder` does the same work in one compiled call per frame
and hands back a small int instead of a tuple, the values staying in a preallocated
array until the caller reads the ones it needs.

:class:`~beamrig.protocol.codec.Decoder` stays the reference: for every frame the two
agree on status, values and E2E counts (``tests/protocol/test_cycle_decode.py``, random
and mutated frames).  Scales, ranges and data IDs come from
:mod:`beamrig.protocol.frames`, as the reference's do.

The returned code packs what a receiver acts on without reading the values::

    bits 0-2  FrameStatus (OK, REPEATED, WRONG_SEQUENCE, WRONG_CRC, WRONG_DLC, OUT_OF_RANGE)
    bits 3-6  the frame's alive counter (0 when the frame had no valid CRC)
    bit  7    any flag of the frame set (a sensor at its range; DRIVE_STATUS: never)

so it stays below 256: CPython's cached small ints, no allocation per frame.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from . import frames as F
from .e2e import CRC8H2F_TABLE, FrameStatus

__all__ = ["CycleDecoder", "STREAMS", "StreamCounts", "status_of", "counter_of", "flagged"]

#: The streams this decoder serves, in the order of its state rows.
_FRAMES = (F.TIP_SENSOR, F.TIP_RATE, F.BASE_ENCODER, F.DRIVE_STATUS)
STREAMS = tuple(frame.kind for frame in _FRAMES)
_TIP, _RATE, _BASE, _STATUS = range(4)
#: values of the last decoded frame of each kind, in ``values``:
#: TIP_SENSOR w(0) [m], φ(0) [rad]; TIP_RATE w_t(0) [m/s]; BASE_ENCODER W [m], W_t [m/s];
#: DRIVE_STATUS state, fault, applied force [N], limited, armed; then the flags a, b
W0, PHI0, WT0, BASE_W, BASE_V, STATE, FAULT, APPLIED, LIMITED, ARMED, FLAG_A, FLAG_B = range(12)
# After the values, in the same float64 array (one array argument: a numba call's cost grows
# with each array it unboxes, a 2-D one most), each stream's E2E state: the last accepted
# counter (-1: none since reset) and the counts (exact as floats far beyond any run's frames).
_STATE_AT, _FIELDS = 16, 5
_LAST, _LOST, _REPEATED, _JUMPS, _WRONG_CRC = range(_FIELDS)

_OK, _REPEATED_ST, _WRONG_SEQ = int(FrameStatus.OK), int(FrameStatus.REPEATED), int(FrameStatus.WRONG_SEQUENCE)
_WRONG_CRC_ST, _WRONG_DLC, _OUT_OF_RANGE = (int(FrameStatus.WRONG_CRC), int(FrameStatus.WRONG_DLC),
                                            int(FrameStatus.OUT_OF_RANGE))


def _signal(frame: F.Frame, name: str) -> F.Signal:
    return next(sig for sig in frame.signals if sig.name == name)


_LENGTH = _signal(F.TIP_SENSOR, "tip_displacement")
_ANGLE = _signal(F.TIP_SENSOR, "tip_rotation")
_VELOCITY = _signal(F.BASE_ENCODER, "base_velocity")
_FORCE = _signal(F.DRIVE_STATUS, "applied_force")
_L_SCALE, _L_RAW = _LENGTH.scale, _LENGTH.raw_maximum
_A_SCALE, _A_RAW = _ANGLE.scale, _ANGLE.raw_maximum
_V_SCALE, _V_RAW = _VELOCITY.scale, _VELOCITY.raw_maximum
_F_SCALE, _F_RAW = _FORCE.scale, _FORCE.raw_maximum

# Read-only tables, frozen into the compiled code as constants (no argument to unbox).
_CRC = np.array(CRC8H2F_TABLE, dtype=np.uint8)
_DATA_IDS = np.array([frame.data_ids for frame in _FRAMES], dtype=np.uint8)
_VALID_STATE = np.zeros(256, dtype=np.bool_)
_VALID_STATE[[int(m) for m in F.DriveState]] = True
_VALID_FAULT = np.zeros(256, dtype=np.bool_)
_VALID_FAULT[[int(m) for m in F.FaultCode]] = True


@numba.njit(cache=True)
def _int24(data: bytes | bytearray, at: int) -> np.int64:
    """The signed little-endian 24-bit integer at bytes at..at+2."""
    raw: np.int64 = np.int64(data[at]) | (np.int64(data[at + 1]) << 8) | (np.int64(data[at + 2]) << 16)
    return raw - (1 << 24) if raw >= (1 << 23) else raw


@numba.njit(cache=True)
def _decode(stream: int, data: bytes | bytearray, values: NDArray[np.float64]) -> int:
    """Check and unpack one frame of ``stream`` (see the module docstring for the code)."""
    if len(data) != 8:
        return _WRONG_DLC
    row = _STATE_AT + _FIELDS * stream
    # profile-2 CRC-8H2F over bytes 1..7, then the counter's data ID
    counter = data[1] & 0x0F
    crc = 0xFF
    for i in range(1, 8):
        crc = _CRC[crc ^ data[i]]
    if (_CRC[crc ^ _DATA_IDS[stream, counter]] ^ 0xFF) != data[0]:
        values[row + _WRONG_CRC] += 1.0
        return _WRONG_CRC_ST
    # the alive counter (SequenceChecker's rule, modulus 16)
    last = values[row + _LAST]
    values[row + _LAST] = counter
    status = _OK
    if last >= 0.0:
        delta = (counter - np.int64(last)) & 0x0F
        if delta == 0:
            values[row + _REPEATED] += 1.0
            status = _REPEATED_ST
        elif delta != 1:
            values[row + _LOST] += delta - 1
            values[row + _JUMPS] += 1.0
            status = _WRONG_SEQ
    flags = data[1] >> 4
    flag_a = (flags & 0x1) != 0
    flag_b = (flags & 0x2) != 0
    in_range: bool | np.bool_ = True  # (local annotations compile to nothing: numba sees the same code)
    if stream == _TIP:
        w, phi = _int24(data, 2), _int24(data, 5)
        in_range = -_L_RAW <= w <= _L_RAW and -_A_RAW <= phi <= _A_RAW
        values[W0] = w * _L_SCALE
        values[PHI0] = phi * _A_SCALE
    elif stream == _RATE:
        v = _int24(data, 2)
        in_range = -_V_RAW <= v <= _V_RAW
        values[WT0] = v * _V_SCALE
        flag_b = False  # TIP_RATE has one flag
    elif stream == _BASE:
        w, v = _int24(data, 2), _int24(data, 5)
        in_range = -_L_RAW <= w <= _L_RAW and -_V_RAW <= v <= _V_RAW
        values[BASE_W] = w * _L_SCALE
        values[BASE_V] = v * _V_SCALE
    else:
        force = (np.int64(data[4]) | (np.int64(data[5]) << 8) | (np.int64(data[6]) << 16)
                 | (np.int64(data[7]) << 24))
        if force >= (1 << 31):
            force -= 1 << 32
        in_range = _VALID_STATE[data[2]] and _VALID_FAULT[data[3]] and -_F_RAW <= force <= _F_RAW
        values[STATE] = data[2]
        values[FAULT] = data[3]
        values[APPLIED] = force * _F_SCALE
        values[LIMITED] = 1.0 if flag_a else 0.0
        values[ARMED] = 1.0 if flag_b else 0.0
    values[FLAG_A] = 1.0 if flag_a else 0.0
    values[FLAG_B] = 1.0 if flag_b else 0.0
    if not in_range and status != _REPEATED_ST:
        status = _OUT_OF_RANGE
    flagged = (flag_a or flag_b) and stream != _STATUS
    return status | (counter << 3) | (128 if flagged else 0)


def status_of(code: int) -> FrameStatus:
    """The :class:`FrameStatus` of a decode code."""
    return FrameStatus(code & 0x7)


def counter_of(code: int) -> int:
    """The alive counter of a decode code."""
    return (code >> 3) & 0xF


def flagged(code: int) -> bool:
    """A sensor frame with a ``*_saturated`` flag set."""
    return bool(code & 0x80)


class StreamCounts:
    """One stream's E2E counts, read from the decoder's state (as
    :class:`~beamrig.protocol.e2e.E2EChecker` has them)."""

    __slots__ = ("_row",)

    def __init__(self, row: np.ndarray) -> None:
        self._row = row  #: a view of the stream's state in CycleDecoder.values

    @property
    def last(self) -> int | None:
        last = int(self._row[_LAST])
        return None if last < 0 else last

    @property
    def lost(self) -> int:
        return int(self._row[_LOST])

    @property
    def repeated(self) -> int:
        return int(self._row[_REPEATED])

    @property
    def jumps(self) -> int:
        return int(self._row[_JUMPS])

    @property
    def wrong_crc(self) -> int:
        return int(self._row[_WRONG_CRC])


class CycleDecoder:
    """Compiled checked decode of the cycle frames; one per receiving node.

    ``decode(stream, data)`` → code (module docstring); the values of the last frame
    of each kind are in :attr:`values` (indices ``W0``, ``PHI0``, ``WT0``, ``BASE_W``,
    ``BASE_V``, ``STATE``, ``FAULT``, ``APPLIED``, ``LIMITED``, ``ARMED``), written only
    when the CRC was valid.  :attr:`stream_of` maps a CAN ID to its stream index;
    :attr:`checkers` maps each kind to its :class:`StreamCounts` (the state after the
    values in the same array).  Compiled (or loaded
    from numba's cache) and warmed up in the constructor.
    """

    def __init__(self) -> None:
        self.values = np.zeros(_STATE_AT + _FIELDS * len(STREAMS))
        self.stream_of = {frame.can_id: i for i, frame in enumerate(_FRAMES)}
        rows = self.values[_STATE_AT:].reshape(len(STREAMS), _FIELDS)
        self.checkers = {kind: StreamCounts(rows[i]) for i, kind in enumerate(STREAMS)}
        self._warm_up()
        self.reset()

    def _warm_up(self) -> None:
        for stream in range(len(STREAMS)):
            for data in (bytes(8), bytearray(8), bytes(3), bytearray(3)):  # python-can: bytearray
                _decode(stream, data, self.values)

    def reset(self) -> None:
        """Forget counter history and counts (as :meth:`Decoder.reset`)."""
        self.values[:] = 0.0
        self.values[_STATE_AT + _LAST::_FIELDS] = -1.0

    def decode(self, stream: int, data: bytes | bytearray) -> int:
        """Check and unpack one frame of stream ``stream`` (``stream_of[can_id]``)."""
        return _decode(stream, data, self.values)
