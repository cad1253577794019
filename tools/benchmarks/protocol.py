"""Protocol codec cost: encode + E2E-checked decode of one frame, in CPython.

``codec_roundtrip_us`` is the force command (the frame on the loop's critical path);
the tip-sensor frame (two int24 fields) is reported beside it.  The CAN wire time of
one 1 kHz cycle is printed for scale.
"""

from __future__ import annotations

from _timing import median_us

from beamrig.cia402 import pdo as cia402_pdo
from beamrig.protocol import frames as F
from beamrig.protocol.codec import Decoder, Encoder

TARGETS = {"codec_roundtrip_us": ("<=", 2.0)}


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
