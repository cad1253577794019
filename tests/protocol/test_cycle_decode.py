"""The compiled cycle-frame decoder agrees with the reference Decoder frame by frame:
status, alive counter, flags, values and every E2E count, on valid, out-of-range,
repeated, jumped, corrupted, random and wrongly sized frames."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamrig.protocol import cycle_decode as C
from beamrig.protocol import frames as F
from beamrig.protocol.codec import Decoder, Encoder
from beamrig.protocol.e2e import E2EProtector, FrameStatus

_FRAMES = {F.FrameKind.TIP_SENSOR: F.TIP_SENSOR, F.FrameKind.TIP_RATE: F.TIP_RATE,
           F.FrameKind.BASE_ENCODER: F.BASE_ENCODER, F.FrameKind.DRIVE_STATUS: F.DRIVE_STATUS}
# where each kind's reference values land in CycleDecoder.values
_VALUE_SLOTS = {
    F.FrameKind.TIP_SENSOR: (C.W0, C.PHI0, C.FLAG_A, C.FLAG_B),
    F.FrameKind.TIP_RATE: (C.WT0, C.FLAG_A),
    F.FrameKind.BASE_ENCODER: (C.BASE_W, C.BASE_V, C.FLAG_A, C.FLAG_B),
    F.FrameKind.DRIVE_STATUS: (C.STATE, C.FAULT, C.APPLIED, C.LIMITED, C.ARMED),
}


def _sealed(kind: F.FrameKind, body7: bytes, counter: int) -> bytes:
    """A frame with a valid CRC for any body (byte 1's low nibble set to ``counter``)."""
    body = bytes([(body7[0] & 0xF0) | counter]) + body7[1:]
    return E2EProtector(_FRAMES[kind].data_ids).seal(body, counter)


def _agree(reference: Decoder, fast: C.CycleDecoder, kind: F.FrameKind, data) -> None:
    can_id = _FRAMES[kind].can_id
    ref_kind, values, status = reference.decode(can_id, bytes(data))
    code = fast.decode(fast.stream_of[can_id], data)
    assert ref_kind is kind
    assert C.status_of(code) is status, (bytes(data).hex(), values)
    if values is not None:
        assert C.counter_of(code) == data[1] & 0xF
        got = tuple(fast.values[i] for i in _VALUE_SLOTS[kind])
        assert all(a == b or (math.isnan(a) and math.isnan(b)) for a, b in zip(got, map(float, values)))
        if kind is not F.FrameKind.DRIVE_STATUS:
            assert C.flagged(code) == any(values[len(values) // 2:] if kind is not F.FrameKind.TIP_RATE
                                          else values[1:])
        else:
            assert not C.flagged(code)
    for stream_kind, counts in fast.checkers.items():
        ref = reference.checkers[stream_kind]
        assert (counts.last, counts.lost, counts.repeated, counts.jumps, counts.wrong_crc) == (
            ref.last, ref.lost, ref.repeated, ref.jumps, ref.wrong_crc)


_kind = st.sampled_from(list(_FRAMES))
_frame = st.one_of(
    st.tuples(st.just("sealed"), st.binary(min_size=7, max_size=7), st.integers(0, 15)),
    st.tuples(st.just("random"), st.binary(min_size=0, max_size=12), st.just(0)),
    st.tuples(st.just("flip"), st.binary(min_size=7, max_size=7), st.integers(0, 63)),
)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.lists(st.tuples(_kind, _frame, st.booleans()), min_size=1, max_size=40))
def test_compiled_decode_equals_the_reference_on_any_frame_sequence(frames):
    reference, fast = Decoder(), C.CycleDecoder()
    for kind, (how, body, n), as_bytearray in frames:
        if how == "sealed":
            data = _sealed(kind, body, n)
        elif how == "flip":  # a valid frame with one bit flipped: never passes the CRC
            frame = bytearray(_sealed(kind, body, n % 16))
            frame[n // 8 % 8] ^= 1 << (n % 8)
            data = bytes(frame)
        else:
            data = body
        _agree(reference, fast, kind, bytearray(data) if as_bytearray else data)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.lists(st.tuples(st.floats(-10, 10), st.floats(-4, 4), st.integers(0, 40)), min_size=1,
                max_size=30))
def test_encoded_measurements_decode_alike_including_saturation_and_gaps(samples):
    sensor, drive = Encoder(F.Node.TIP_SENSOR), Encoder(F.Node.DRIVE)
    reference, fast = Decoder(), C.CycleDecoder()
    for a, b, cycle in samples:  # cycles jump, repeat and go back: every sequence status
        _agree(reference, fast, F.FrameKind.TIP_SENSOR, sensor.encode_tip_sensor(a, b, cycle))
        _agree(reference, fast, F.FrameKind.TIP_RATE, sensor.encode_tip_rate(b, cycle))
        _agree(reference, fast, F.FrameKind.BASE_ENCODER, drive.encode_base_encoder(a / 3, b, cycle))
        state = F.DriveState(cycle % 3)
        _agree(reference, fast, F.FrameKind.DRIVE_STATUS,
               drive.encode_drive_status(state, F.FaultCode.NONE, b, limited=cycle % 2 == 0,
                                         armed=cycle % 5 == 0, cycle=cycle))


def test_reset_forgets_the_counter_history():
    fast, sensor = C.CycleDecoder(), Encoder(F.Node.TIP_SENSOR)
    stream = fast.stream_of[F.TIP_SENSOR.can_id]
    fast.decode(stream, sensor.encode_tip_sensor(0.0, 0.0, 3))
    assert C.status_of(fast.decode(stream, sensor.encode_tip_sensor(0.0, 0.0, 3))) is FrameStatus.REPEATED
    fast.reset()
    assert fast.checkers[F.FrameKind.TIP_SENSOR].last is None
    assert C.status_of(fast.decode(stream, sensor.encode_tip_sensor(0.0, 0.0, 3))) is FrameStatus.OK


@pytest.mark.parametrize("kind", list(_FRAMES))
def test_codes_stay_small_ints(kind):
    """Below 256 CPython hands out cached ints: no allocation per decoded frame."""
    fast = C.CycleDecoder()
    stream = fast.stream_of[_FRAMES[kind].can_id]
    for counter in range(16):
        assert 0 <= fast.decode(stream, _sealed(kind, bytes([0xF0]) + bytes(6), counter)) < 256
