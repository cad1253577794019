"""SYNC replies carry the SYNC cycle mod 16 as their alive counter (PROTOCOL.md §4)."""

import pytest

from beamrig.protocol import frames as F
from beamrig.protocol.codec import Decoder, Encoder
from beamrig.protocol.e2e import FrameStatus


@pytest.mark.parametrize("kind, encode", [
    (F.FrameKind.TIP_SENSOR, lambda e, c: e.encode_tip_sensor(0.01, 0.002, c)),
    (F.FrameKind.TIP_RATE, lambda e, c: e.encode_tip_rate(0.1, c)),
    (F.FrameKind.BASE_ENCODER, lambda e, c: e.encode_base_encoder(0.01, 0.1, c)),
    (F.FrameKind.DRIVE_STATUS, lambda e, c: e.encode_drive_status(1, 0, 0.5, cycle=c)),
])
def test_reply_counter_is_the_sync_cycle(kind, encode):
    frame = next(f for f in F.FRAMES if f.kind == kind)
    encoder, decoder = Encoder(frame.sender), Decoder()
    statuses = []
    for cycle in (17, 18, 19, 21, 22):  # SYNC 20 was missed by the node
        data = encode(encoder, cycle)
        assert data[1] & 0x0F == cycle & 0x0F
        statuses.append(decoder.decode(frame.can_id, data)[2])
        assert decoder.checkers[kind].last == cycle & 0x0F
    assert statuses == [FrameStatus.OK] * 3 + [FrameStatus.WRONG_SEQUENCE, FrameStatus.OK]
    # without a cycle the counter simply continues
    assert encode(encoder, None)[1] & 0x0F == 23 & 0x0F
