"""The struct codec against the golden vectors and against cantools, byte for byte."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamrig.errors import ProtocolError
from beamrig.protocol import frames as F
from beamrig.protocol.codec import Decoder, Encoder
from beamrig.protocol.e2e import FrameStatus

from .conftest import cantools_decode, cantools_encode

UNTRUSTED = {FrameStatus.WRONG_CRC, FrameStatus.WRONG_DLC, FrameStatus.UNKNOWN_ID}


def _vector_frames(vectors):
    for case in vectors["cases"]:
        for entry in case["frames"]:
            yield case["name"], entry


def test_vectors_cover_every_frame_kind_and_every_status(vectors):
    entries = [e for _, e in _vector_frames(vectors)]
    assert {e["frame"] for e in entries} >= {f.name for f in F.FRAMES} - {
        "EMCY_CONTROLLER", "EMCY_TIP_SENSOR", "HEARTBEAT_CONTROLLER", "HEARTBEAT_DRIVE"}
    assert {e["status"] for e in entries} == {s.name for s in FrameStatus}


def test_decoder_reproduces_every_golden_vector(vectors):
    for case in vectors["cases"]:
        decoder = Decoder()
        for entry in case["frames"]:
            kind, values, status = decoder.decode(int(entry["id"], 16), bytes.fromhex(entry["data"]))
            assert status.name == entry["status"], (case["name"], entry)
            if "values" not in entry:
                assert values is None
                continue
            frame = F.BY_ID[int(entry["id"], 16)]
            assert kind is frame.kind
            assert dict(zip((s.name for s in frame.signals), values)) == entry["values"], case["name"]


def test_cantools_decodes_the_golden_vectors_to_the_same_values(db, vectors):
    for name, entry in _vector_frames(vectors):
        if "values" not in entry:
            continue
        frame = F.BY_ID[int(entry["id"], 16)]
        decoded = cantools_decode(db, frame, bytes.fromhex(entry["data"]))
        for sig in frame.signals:
            assert decoded[sig.name] == entry["values"][sig.name], (name, sig.name)


def test_encoder_reproduces_every_usable_protected_vector(vectors):
    encoders = {F.FrameKind.TIP_SENSOR: ("encode_tip_sensor", 2),
                F.FrameKind.TIP_RATE: ("encode_tip_rate", 1),
                F.FrameKind.BASE_ENCODER: ("encode_base_encoder", 2),
                F.FrameKind.FORCE_COMMAND: ("encode_force_command", 2),
                F.FrameKind.DRIVE_CONTROL: ("encode_drive_control", 1)}
    checked = 0
    for _, entry in _vector_frames(vectors):
        frame = F.BY_ID.get(int(entry["id"], 16))
        if frame is None or frame.kind not in encoders or entry["status"] not in ("OK", "WRONG_SEQUENCE"):
            continue
        data = bytes.fromhex(entry["data"])
        method, n_inputs = encoders[frame.kind]
        encoder = Encoder(F.Node.CONTROLLER)
        encoder.protectors[frame.kind].counter = data[1] & 0x0F
        inputs = [entry["values"][s.name] for s in frame.signals][:n_inputs]
        if any(entry["values"].get(s.name) for s in frame.signals if s.rule == "flag"):
            continue  # saturated inputs are not recoverable from the clamped values
        assert getattr(encoder, method)(*inputs) == data
        checked += 1
    assert checked >= 8


# ----------------------------------------------------------------- property tests vs cantools

def _in_range(sig: F.Signal):
    if sig.choices is not None:
        return st.sampled_from([int(c) for c in sig.choices])
    return st.integers(sig.raw_minimum, sig.raw_maximum).map(
        lambda raw: raw * sig.scale if sig.scale != 1 else raw)


def _values(frame: F.Frame):
    return st.tuples(*(_in_range(s) for s in frame.signals))


def _encode(encoder: Encoder, frame: F.Frame, v: tuple) -> bytes:
    kind = frame.kind
    if kind is F.FrameKind.TIP_SENSOR:
        return encoder.encode_tip_sensor(v[0], v[1])
    if kind is F.FrameKind.TIP_RATE:
        return encoder.encode_tip_rate(v[0])
    if kind is F.FrameKind.BASE_ENCODER:
        return encoder.encode_base_encoder(v[0], v[1])
    if kind is F.FrameKind.FORCE_COMMAND:
        return encoder.encode_force_command(v[0], v[1])
    if kind is F.FrameKind.DRIVE_STATUS:
        return encoder.encode_drive_status(v[0], v[1], v[2], limited=bool(v[3]), armed=bool(v[4]))
    if kind is F.FrameKind.DRIVE_CONTROL:
        return encoder.encode_drive_control(v[0])
    raise AssertionError(kind)


def _normalise(frame: F.Frame, values: tuple) -> tuple:
    """Inputs the encoder cannot set (saturation flags) are what a clean encode produces."""
    return tuple(0 if s.rule == "flag" and frame.kind is not F.FrameKind.DRIVE_STATUS else v
                 for s, v in zip(frame.signals, values))


PROTECTED = [f for f in F.FRAMES if f.protected]


@pytest.mark.parametrize("frame", PROTECTED, ids=lambda f: f.name)
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_protected_frames_agree_with_cantools_byte_for_byte(db, frame, data):
    values = _normalise(frame, data.draw(_values(frame)))
    counter = data.draw(st.integers(0, 15))
    encoder = Encoder(F.Node.CONTROLLER)
    encoder.protectors[frame.kind].counter = counter
    ours = _encode(encoder, frame, values)
    assert ours == cantools_encode(db, frame, values, counter)
    kind, decoded, status = Decoder().decode(frame.can_id, ours)
    assert (kind, status) == (frame.kind, FrameStatus.OK)
    reference = cantools_decode(db, frame, ours)
    assert decoded == tuple(reference[s.name] for s in frame.signals)


@settings(max_examples=150, deadline=None)
@given(cycle=st.integers(0, 2**32 - 1), period=st.integers(1, 65535),
       fault=st.sampled_from(list(F.FaultCode)), severity=st.sampled_from(list(F.Severity)),
       detail=st.integers(0, 65535), state=st.sampled_from(list(F.NmtState)),
       node=st.sampled_from(list(F.Node)))
def test_unprotected_frames_agree_with_cantools(db, cycle, period, fault, severity, detail, state, node):
    encoder = Encoder(node)
    assert encoder.encode_sync(cycle, period) == cantools_encode(db, F.SYNC, (cycle, period))
    assert encoder.encode_emcy(fault, severity, detail, cycle) == cantools_encode(
        db, F.EMCY[node], (fault, severity, detail, cycle))
    assert encoder.encode_heartbeat(state) == cantools_encode(
        db, F.HEARTBEAT[node], (state, F.PROTOCOL_VERSION, 0))
    assert encoder.encode_estop(fault) == cantools_encode(db, F.ESTOP, (int(node), fault))


# ----------------------------------------------------------------- clamping and rejection

@pytest.mark.parametrize("w0, phi0, flags", [
    (8.5, 0.0, (True, False)), (-1e9, 0.0, (True, False)), (0.0, 2.0, (False, True)),
    (math.inf, -math.inf, (True, True)), (8.0, -F.ANGLE_LIMIT_RAD, (False, False))])
def test_tip_sensor_saturates_and_flags(w0, phi0, flags):
    data = Encoder(F.Node.TIP_SENSOR).encode_tip_sensor(w0, phi0)
    _, values, status = Decoder().decode(F.TIP_SENSOR.can_id, data)
    assert status is FrameStatus.OK
    assert values[0] == pytest.approx(max(-8.0, min(8.0, w0)))
    assert values[1] == pytest.approx(max(-F.ANGLE_LIMIT_RAD, min(F.ANGLE_LIMIT_RAD, phi0)))
    assert values[2:] == flags


def test_base_encoder_and_tip_rate_saturate_and_flag():
    decoder = Decoder()
    _, values, _ = decoder.decode(F.BASE_ENCODER.can_id, Encoder(2).encode_base_encoder(-9.0, 9.0))
    assert values == (-8.0, 8.0, True, True)
    _, values, _ = decoder.decode(F.TIP_RATE.can_id, Encoder(3).encode_tip_rate(-100.0))
    assert values == (-8.0, True)


@pytest.mark.parametrize("call", [
    lambda e: e.encode_force_command(10_000.001),
    lambda e: e.encode_force_command(-math.inf),
    lambda e: e.encode_force_command(math.nan),
    lambda e: e.encode_drive_status(F.DriveState.ENABLED, F.FaultCode.NONE, 2e4),
    lambda e: e.encode_drive_status(7, F.FaultCode.NONE, 0.0),
    lambda e: e.encode_drive_status(F.DriveState.FAULT, 200, 0.0),
    lambda e: e.encode_drive_control(0),
    lambda e: e.encode_tip_sensor(math.nan, 0.0),
    lambda e: e.encode_base_encoder(0.0, math.nan),
    lambda e: e.encode_tip_rate(math.nan),
    lambda e: e.encode_sync(1, 0),
    lambda e: e.encode_sync(1, 70_000),
    lambda e: e.encode_heartbeat(3),
    lambda e: e.encode_emcy(F.FaultCode.INTERNAL, F.Severity.FAULT, 70_000),
])
def test_out_of_range_inputs_are_rejected(call):
    with pytest.raises(ProtocolError):
        call(Encoder(F.Node.CONTROLLER))


def test_counters_wrap():
    encoder = Encoder(F.Node.CONTROLLER)
    _, values, _ = Decoder().decode(F.SYNC.can_id, encoder.encode_sync(2**32 + 5, 1000))
    assert values == (5, 1000)
    _, values, _ = Decoder().decode(F.FORCE_COMMAND.can_id, encoder.encode_force_command(0.0, 70_000))
    assert values == (0.0, 70_000 & 0xFFFF)


# ----------------------------------------------------------------- classification

def test_wrong_dlc_and_unknown_id():
    decoder = Decoder()
    good = Encoder(F.Node.CONTROLLER).encode_force_command(1.0)
    for data in (good[:7], good + b"\x00", b""):
        assert decoder.decode(F.FORCE_COMMAND.can_id, data) == (
            F.FrameKind.FORCE_COMMAND, None, FrameStatus.WRONG_DLC)
    assert decoder.decode(0x7FF, good) == (F.FrameKind.UNKNOWN, None, FrameStatus.UNKNOWN_ID)
    # a truncated e-stop still says "e-stop"
    assert decoder.decode(F.ESTOP.can_id, b"")[0] is F.FrameKind.ESTOP


def test_stale_counter_and_lost_frames_in_a_command_stream():
    encoder, decoder = Encoder(F.Node.CONTROLLER), Decoder()
    stream = [encoder.encode_force_command(0.5 * k, k) for k in range(6)]
    feed = [stream[0], stream[1], stream[1], stream[4], stream[5]]
    statuses = [decoder.decode(F.FORCE_COMMAND.can_id, d)[2] for d in feed]
    assert statuses == [FrameStatus.OK, FrameStatus.OK, FrameStatus.REPEATED,
                        FrameStatus.WRONG_SEQUENCE, FrameStatus.OK]
    checker = decoder.checkers[F.FrameKind.FORCE_COMMAND]
    assert (checker.lost, checker.repeated) == (2, 1)


def test_bad_crc_has_no_values():
    data = bytearray(Encoder(F.Node.DRIVE).encode_base_encoder(0.1, 0.2))
    data[3] ^= 0x04
    assert Decoder().decode(F.BASE_ENCODER.can_id, data) == (
        F.FrameKind.BASE_ENCODER, None, FrameStatus.WRONG_CRC)


def test_streams_are_checked_independently():
    controller, drive, decoder = Encoder(F.Node.CONTROLLER), Encoder(F.Node.DRIVE), Decoder()
    for k in range(20):
        assert decoder.decode(F.FORCE_COMMAND.can_id, controller.encode_force_command(k))[2] is FrameStatus.OK
        if k % 2 == 0:
            assert decoder.decode(F.BASE_ENCODER.can_id, drive.encode_base_encoder(0.0, 0.0))[2] is FrameStatus.OK


def test_received_out_of_range_values_are_flagged_but_authentic():
    from beamrig.protocol.e2e import profile2_crc

    def sealed(frame: F.Frame, body: bytes) -> bytes:
        return bytes([profile2_crc(b"\x00" + body, frame.data_ids[body[0] & 0x0F])]) + body

    too_far = (8_000_001).to_bytes(3, "little", signed=True)
    tip = sealed(F.TIP_SENSOR, b"\x00" + too_far + bytes(3))
    kind, values, status = Decoder().decode(F.TIP_SENSOR.can_id, tip)
    assert status is FrameStatus.OUT_OF_RANGE and values[0] == pytest.approx(8.000001)
    bad_state = sealed(F.DRIVE_STATUS, b"\x00\x09\x00" + bytes(4))
    assert Decoder().decode(F.DRIVE_STATUS.can_id, bad_state)[1:] == ((9, F.FaultCode.NONE, 0.0, False, False),
                                                                     FrameStatus.OUT_OF_RANGE)
    assert Decoder().decode(F.DRIVE_CONTROL.can_id, sealed(F.DRIVE_CONTROL, bytes(7)))[2] is FrameStatus.OUT_OF_RANGE


def test_decode_accepts_python_can_bytearrays():
    data = bytearray(Encoder(F.Node.TIP_SENSOR).encode_tip_sensor(0.001, -0.002))
    assert Decoder().decode(F.TIP_SENSOR.can_id, data)[1][:2] == pytest.approx((0.001, -0.002))


def test_decoder_reset_resynchronises():
    encoder, decoder = Encoder(F.Node.CONTROLLER), Decoder()
    first = encoder.encode_force_command(1.0)
    decoder.decode(F.FORCE_COMMAND.can_id, first)
    decoder.reset()
    assert decoder.decode(F.FORCE_COMMAND.can_id, first)[2] is FrameStatus.OK
