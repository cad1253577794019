"""Shared fixtures: the DBC through cantools (the reference codec) and the golden vectors."""

from __future__ import annotations

import json
from pathlib import Path

import cantools
import pytest

from beamrig.protocol import frames as F
from beamrig.protocol.e2e import profile2_crc

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware-protocol"


@pytest.fixture(scope="session")
def db():
    return cantools.database.load_file(FIRMWARE / "beamrig.dbc", strict=True)


@pytest.fixture(scope="session")
def vectors():
    return json.loads((FIRMWARE / "vectors.json").read_text())


def cantools_encode(db, frame: F.Frame, values: tuple, counter: int = 0) -> bytes:
    """Reference encoding: cantools packs the signals (strict), cantools' E2E helper adds the CRC."""
    from cantools.autosar.end_to_end import apply_profile2_crc

    signals = {sig.name: value for sig, value in zip(frame.signals, values)}
    if frame.protected:
        signals.update(crc=0, counter=counter)
    data = db.get_message_by_frame_id(frame.can_id).encode(signals, strict=True)
    if frame.protected:
        data = bytes(apply_profile2_crc(data, frame.data_ids[counter]))
        assert data[0] == profile2_crc(data, frame.data_ids[counter])
    return bytes(data)


def cantools_decode(db, frame: F.Frame, data: bytes) -> dict:
    return db.get_message_by_frame_id(frame.can_id).decode(data, decode_choices=False)
