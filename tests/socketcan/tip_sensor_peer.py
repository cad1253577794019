"""A tip sensor alone on a SocketCAN bus: TIP_SENSOR of a beam at rest on every beamrig SYNC.

For runs whose stage drive is a separate CANopen device (the CANopenNode test drive):
``beamrig control --drive cia402`` needs the tip sensor's frame each cycle besides the
drive's TPDOs, and ``beamrig plant`` would bring a drive of its own.  This node answers
SYNC (0x010) with TIP_SENSOR (w(0) = 0, φ(0) = 0, the alive counter of that SYNC) and sends
its heartbeat every 100 ms, like the plant's tip sensor; nothing else.  It imports only
python-can and beamrig's codec (seconds under TCG, not the plant's tens).

usage: python -m tests.socketcan.tip_sensor_peer IFACE   (stops on SIGTERM/SIGINT; prints
"tip-sensor: ready" on stderr once it listens)
"""

from __future__ import annotations

import signal
import struct
import sys
import time

from beamrig.protocol import frames as F
from beamrig.protocol.bus import filters_for, open_bus
from beamrig.protocol.codec import Encoder

READY_LINE = "tip-sensor: ready"
_SYNC = struct.Struct("<IH")


def serve(iface: str) -> int:
    stop = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.append(True))
    encoder = Encoder(F.Node.TIP_SENSOR)
    answered = 0
    with open_bus(iface, filters=filters_for([F.SYNC.can_id])) as bus:
        print(READY_LINE, file=sys.stderr, flush=True)
        next_heartbeat = 0.0
        while not stop:
            now = time.monotonic()
            if now >= next_heartbeat:
                next_heartbeat = now + F.HEARTBEAT_PERIOD_S
                bus.send(_message(encoder.heartbeat_id, encoder.encode_heartbeat(F.NmtState.OPERATIONAL)))
            msg = bus.recv(timeout=0.02)
            if msg is None or msg.arbitration_id != F.SYNC.can_id or len(msg.data) != _SYNC.size:
                continue
            cycle, _period = _SYNC.unpack(bytes(msg.data))
            bus.send(_message(F.TIP_SENSOR.can_id, encoder.encode_tip_sensor(0.0, 0.0, cycle)))
            answered += 1
    print(f"tip-sensor: answered {answered} SYNCs", file=sys.stderr, flush=True)
    return 0


def _message(can_id: int, data: bytes):
    import can

    return can.Message(arbitration_id=can_id, data=data, is_extended_id=False)


if __name__ == "__main__":
    sys.exit(serve(sys.argv[1]))
