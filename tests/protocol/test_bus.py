"""``--bus`` parsing and opening on virtual and udp_multicast buses (SocketCAN when present)."""

from __future__ import annotations

import socket
import uuid

import pytest

from beamrig.errors import ProtocolError
from beamrig.protocol import frames as F
from beamrig.protocol.bus import (UDP_GROUP, frame_message, open_bus, parse_bus_spec,
                                  receive_filters)
from beamrig.protocol.codec import Decoder, Encoder
from beamrig.protocol.e2e import FrameStatus


def _has_af_can() -> bool:
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
    except (AttributeError, OSError):
        return False
    return True


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET6, socket.SOCK_DGRAM) as probe:
        probe.bind(("::1", 0))
        return probe.getsockname()[1]


@pytest.mark.parametrize("spec, expected", [
    ("can0", ("socketcan", {"channel": "can0"})),
    ("vcan12", ("socketcan", {"channel": "vcan12"})),
    ("socketcan:can_rig", ("socketcan", {"channel": "can_rig"})),
    ("virtual:rig", ("virtual", {"channel": "rig"})),
    ("virtual", ("virtual", {"channel": "beamrig"})),
    ("udp_multicast", ("udp_multicast", {"channel": UDP_GROUP, "port": 43113})),
    ("udp_multicast:47001", ("udp_multicast", {"channel": UDP_GROUP, "port": 47001})),
    ("pcan:PCAN_USBBUS1", ("pcan", {"channel": "PCAN_USBBUS1"})),
    ("slcan:/dev/ttyACM0", ("slcan", {"channel": "/dev/ttyACM0"})),
])
def test_parse_bus_spec(spec, expected):
    assert parse_bus_spec(spec) == expected


@pytest.mark.parametrize("spec", ["", "cann0", "nosuch:0", "udp_multicast:0", "udp_multicast:x", "pcan:"])
def test_malformed_spec_is_a_protocol_error(spec):
    with pytest.raises(ProtocolError, match="bus"):
        parse_bus_spec(spec)


def test_virtual_bus_round_trip_and_default_filters():
    channel = f"virtual:{uuid.uuid4().hex}"
    with open_bus(channel) as sender, open_bus(channel) as receiver:
        sender.send(frame_message(0x555, bytes(8)))  # not a protocol ID: filtered out
        data = Encoder(F.Node.CONTROLLER).encode_force_command(2.5, 9)
        sender.send(frame_message(F.FORCE_COMMAND.can_id, data))
        msg = receiver.recv(1.0)
        assert msg is not None and msg.arbitration_id == F.FORCE_COMMAND.can_id
        assert not msg.is_extended_id and not msg.is_fd
        assert Decoder().decode(msg.arbitration_id, msg.data) == (
            F.FrameKind.FORCE_COMMAND, (2.5, 9), FrameStatus.OK)
        assert receiver.recv(0.05) is None


def test_receive_filters_keep_a_node_to_what_it_consumes():
    channel = f"virtual:{uuid.uuid4().hex}"
    with open_bus(channel) as sender, open_bus(channel, filters=receive_filters(F.Node.DRIVE)) as drive:
        for frame in (F.TIP_SENSOR, F.SYNC, F.DRIVE_STATUS, F.FORCE_COMMAND):
            sender.send(frame_message(frame.can_id, bytes(frame.dlc)))
        received = [drive.recv(0.2) for _ in range(3)]
        assert [m.arbitration_id for m in received if m] == [F.SYNC.can_id, F.FORCE_COMMAND.can_id]


def test_udp_multicast_round_trip_on_a_unique_port():
    spec = f"udp_multicast:{_free_udp_port()}"
    with open_bus(spec, filters=receive_filters(F.Node.DRIVE)) as drive, \
            open_bus(spec, filters=receive_filters(F.Node.CONTROLLER)) as controller:
        data = Encoder(F.Node.CONTROLLER).encode_force_command(-1.0, 3)
        controller.send(frame_message(F.FORCE_COMMAND.can_id, data))
        msg = drive.recv(2.0)
        assert msg is not None and bytes(msg.data) == data
        # udp_multicast echoes own frames; the controller's filters drop its own command
        assert controller.recv(0.1) is None


def test_missing_socketcan_interface_names_what_was_tried():
    with pytest.raises(ProtocolError, match=r"^no CAN interface 'vcan97' \(socketcan: .+\)$"):
        open_bus("vcan97")


def test_missing_driver_names_what_was_tried():
    with pytest.raises(ProtocolError, match=r"^no CAN interface 'pcan:PCAN_USBBUS1' \(pcan: .+\)$"):
        open_bus("pcan:PCAN_USBBUS1", bitrate=1_000_000)


@pytest.mark.parametrize("spec", ["kvaser:0", "slcan:/nonexistent/tty", "neovi:0"])
def test_any_driver_failure_is_a_protocol_error(spec):
    """python-can's drivers raise what they like (kvaser without canlib: NameError)."""
    with pytest.raises(ProtocolError, match=rf"^no CAN interface '{spec}' \({spec.split(':')[0]}: .+\)$"):
        open_bus(spec)


def test_close_is_idempotent():
    bus = open_bus(f"virtual:{uuid.uuid4().hex}")
    bus.shutdown()
    bus.shutdown()


@pytest.mark.socketcan
@pytest.mark.skipif(not _has_af_can(), reason="no AF_CAN in this kernel (no SocketCAN)")
def test_socketcan_round_trip(bus_spec):
    spec = bus_spec or "vcan0"
    if not spec.startswith(("can", "vcan", "socketcan:")):
        pytest.skip(f"--bus {spec} is not SocketCAN")
    with open_bus(spec, receive_own_messages=True) as bus:
        data = Encoder(F.Node.CONTROLLER).encode_sync(1, 1000)
        bus.send(frame_message(F.SYNC.can_id, data))
        msg = bus.recv(1.0)
        assert msg is not None and bytes(msg.data) == data
