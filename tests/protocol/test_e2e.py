"""CRC-8H2F, profile-2 CRC and the receiver classification."""

from __future__ import annotations

import pytest
from cantools.autosar.end_to_end import compute_profile2_crc
from hypothesis import given
from hypothesis import strategies as st

from beamrig.protocol import e2e
from beamrig.protocol.e2e import E2EChecker, E2EProtector, FrameStatus, SequenceChecker


def _bitwise_crc8h2f(data: bytes) -> int:
    """Textbook MSB-first CRC, no table: the reference for the table-driven versions."""
    crc = 0xFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x2F) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def test_crc8h2f_check_value():
    assert e2e.crc8h2f(b"123456789") == 0xDF == _bitwise_crc8h2f(b"123456789")


@given(st.binary(min_size=0, max_size=16))
def test_crc8h2f_matches_the_bitwise_definition(data):
    assert e2e.crc8h2f(data) == _bitwise_crc8h2f(data)


@given(st.binary(min_size=8, max_size=8), st.integers(0, 255))
def test_profile2_crc_matches_cantools_and_the_two_byte_table(frame, data_id):
    expected = compute_profile2_crc(frame, data_id)
    assert e2e.profile2_crc(frame, data_id) == expected
    assert e2e._crc8_frame(frame, data_id) == expected


def _stream(n: int, index: int = 4) -> list[bytes]:
    ids = tuple(16 * index + c for c in range(16))
    protector = E2EProtector(ids)
    frames = []
    for k in range(n):
        counter = protector.next_counter()
        frames.append(protector.seal(bytes([counter, k & 0xFF, 1, 2, 3, 4, 5]), counter))
    return frames


def _checker(index: int = 4) -> E2EChecker:
    return E2EChecker(tuple(16 * index + c for c in range(16)))


def test_in_order_stream_is_ok_through_the_counter_wrap():
    checker = _checker()
    assert [checker.check_frame(f) for f in _stream(40)] == [FrameStatus.OK] * 40
    assert (checker.lost, checker.repeated, checker.wrong_crc) == (0, 0, 0)


def test_repeated_frame_is_reported_and_does_not_advance():
    frames = _stream(3)
    checker = _checker()
    statuses = [checker.check_frame(f) for f in (frames[0], frames[0], frames[0], frames[1])]
    assert statuses == [FrameStatus.OK, FrameStatus.REPEATED, FrameStatus.REPEATED, FrameStatus.OK]
    assert checker.repeated == 2


@pytest.mark.parametrize("gap", [1, 2, 7, 14])
def test_lost_frames_give_wrong_sequence_and_are_counted(gap):
    frames = _stream(20)
    checker = _checker()
    assert checker.check_frame(frames[0]) is FrameStatus.OK
    assert checker.check_frame(frames[1 + gap]) is FrameStatus.WRONG_SEQUENCE
    assert checker.lost == gap
    assert checker.check_frame(frames[2 + gap]) is FrameStatus.OK


def test_every_single_bit_flip_is_a_wrong_crc():
    frame = _stream(1)[0]
    for bit in range(64):
        corrupted = bytearray(frame)
        corrupted[bit // 8] ^= 1 << (bit % 8)
        assert _checker().check_frame(bytes(corrupted)) is FrameStatus.WRONG_CRC, bit


def test_frame_of_another_stream_is_a_wrong_crc_for_every_counter():
    for frame in _stream(16, index=1):
        assert _checker(index=4).check_frame(frame) is FrameStatus.WRONG_CRC


def test_wrong_crc_leaves_the_counter_state_alone():
    frames = _stream(3)
    checker = _checker()
    checker.check_frame(frames[0])
    bad = bytearray(frames[1])
    bad[0] ^= 0xFF
    assert checker.check_frame(bytes(bad)) is FrameStatus.WRONG_CRC
    assert checker.check_frame(frames[1]) is FrameStatus.OK
    assert checker.wrong_crc == 1


def test_reset_accepts_any_next_counter():
    frames = _stream(10)
    checker = _checker()
    checker.check_frame(frames[0])
    checker.reset()
    assert checker.check_frame(frames[7]) is FrameStatus.OK


def test_sequence_checker_wraps_at_its_modulus():
    seq = SequenceChecker(1 << 32)
    assert [seq.check(v) for v in ((1 << 32) - 1, 0, 0, 3)] == [
        FrameStatus.OK, FrameStatus.OK, FrameStatus.REPEATED, FrameStatus.WRONG_SEQUENCE]
    assert seq.lost == 2


def test_usable_statuses():
    assert e2e.USABLE == {FrameStatus.OK, FrameStatus.WRONG_SEQUENCE}
