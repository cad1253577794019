"""Protocol codec cost: encode + E2E-checked decode of one frame, in CPython.

``codec_roundtrip_us`` is the force command (the frame on the loop's critical path);
the tip-sensor frame (two int24 fields) is reported beside it.  The CAN wire time of
one 1 kHz cycle is printed for scale.

``cycle_decode_us``: the controller's decode of one cycle's three replies (TIP_SENSOR,
BASE_ENCODER, DRIVE_STATUS) with the compiled decoder (``protocol/cycle_decode.py``) and
the reads of the values it takes, beside the same with the reference ``Decoder``
(``cycle_decode_reference_us``), back to back and after a 0.5 ms sleep each (``_cold``),
with the PM QoS request held as the loop holds it.
"""

from __future__ import annotations

from _timing import median_after_sleep_us, median_us

from beamrig.cia402 import pdo as cia402_pdo
from beamrig.protocol import cycle_decode as CD
from beamrig.protocol import frames as F
from beamrig.protocol.codec import Decoder, Encoder
from beamrig.rig.scheduler import CpuLatencyHold

TARGETS = {"codec_roundtrip_us": ("<=", 2.0), "cycle_decode_speedup": (">=", 1.5)}


def _cycle_decodes():
    """Two functions decoding one cycle's replies as the controller takes them."""
    sensor, drive = Encoder(F.Node.TIP_SENSOR), Encoder(F.Node.DRIVE)
    tip = bytearray(sensor.encode_tip_sensor(0.0123, -0.0021, 5))  # python-can's Message.data
    base = bytearray(drive.encode_base_encoder(0.0031, 0.01, 5))
    status = bytearray(drive.encode_drive_status(F.DriveState.ENABLED, F.FaultCode.NONE, 1.5, cycle=5))
    ids = (F.TIP_SENSOR.can_id, F.BASE_ENCODER.can_id, F.DRIVE_STATUS.can_id)
    reference, fast = Decoder(), CD.CycleDecoder()
    decode, fast_decode, values = reference.decode, fast.decode, fast.values
    streams = tuple(fast.stream_of[i] for i in ids)
    states = {int(m): m for m in F.DriveState}

    def with_reference():
        _, (w0, phi0, *_), _ = decode(ids[0], tip)
        _, (base_w, *_), _ = decode(ids[1], base)
        _, (state, fault, _, _, armed), _ = decode(ids[2], status)

    def compiled():
        fast_decode(streams[0], tip)
        w0, phi0 = values.item(CD.W0), values.item(CD.PHI0)  # noqa: F841 - read as the loop reads them
        fast_decode(streams[1], base)
        base_w = values.item(CD.BASE_W)  # noqa: F841
        fast_decode(streams[2], status)
        state, armed = states[int(values.item(CD.STATE))], values.item(CD.ARMED) != 0.0  # noqa: F841

    return with_reference, compiled


def _cycle_decode_metrics() -> dict[str, float]:
    with_reference, compiled = _cycle_decodes()
    out = {}
    with CpuLatencyHold(0):
        out["cycle_decode_us"] = median_us(compiled, inner=20_000, repeats=15)
        out["cycle_decode_reference_us"] = median_us(with_reference, inner=20_000, repeats=15)
        out["cycle_decode_us_cold"] = median_after_sleep_us(compiled)
        out["cycle_decode_reference_us_cold"] = median_after_sleep_us(with_reference)
    out["cycle_decode_speedup"] = out["cycle_decode_reference_us"] / out["cycle_decode_us"]
    out["cycle_decode_speedup_cold"] = out["cycle_decode_reference_us_cold"] / out["cycle_decode_us_cold"]
    return out


def run() -> dict[str, float]:
    controller, sensor, decoder = Encoder(F.Node.CONTROLLER), Encoder(F.Node.TIP_SENSOR), Decoder()
    decode = decoder.decode
    command_id, tip_id = F.FORCE_COMMAND.can_id, F.TIP_SENSOR.can_id
    encode_command, encode_tip = controller.encode_force_command, sensor.encode_tip_sensor

    def command_roundtrip() -> None:
        decode(command_id, encode_command(1.234, 7))

    def tip_roundtrip() -> None:
        decode(tip_id, encode_tip(0.012345, -0.002468))

    command_data = encode_command(1.234, 7)
    # A repeated frame walks the full check path (CRC, counter) without resetting anything.
    decode(command_id, command_data)
    return {
        **_cycle_decode_metrics(),
        "codec_roundtrip_us": median_us(command_roundtrip, inner=20_000, repeats=15),
        "codec_tip_sensor_roundtrip_us": median_us(tip_roundtrip, inner=20_000, repeats=15),
        "codec_encode_command_us": median_us(lambda: encode_command(1.234, 7), inner=20_000, repeats=15),
        "codec_decode_command_us": median_us(lambda: decode(command_id, command_data), inner=20_000, repeats=15),
        "can_cycle_wire_time_worst_us": F.cycle_wire_time_s(1e-3) * 1e6,
        "can_cycle_wire_time_best_us": F.cycle_wire_time_s(1e-3, worst_case=False) * 1e6,
        # the same 1 kHz cycle with a CiA 402 drive (CANopen SYNC, TPDO1/2, RPDO1: cia402/pdo.py)
        "cia402_cycle_wire_time_us_1mbit": cia402_pdo.cycle_wire_time_s(1e-3) * 1e6,
        "cia402_cycle_wire_time_best_us_1mbit": cia402_pdo.cycle_wire_time_s(1e-3, worst_case=False) * 1e6,
    }
