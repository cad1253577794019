"""SocketCAN specifics below the rig: kernel receive filters and error frames.

:func:`beamrig.protocol.bus.open_bus` hands the node's filters to python-can,
which installs them on the raw socket (``CAN_RAW_FILTER``), so foreign frames
are dropped in the kernel and never cost the loop a wake-up.  Error frames are
not subject to those filters: python-can enables them (``CAN_RAW_ERR_FILTER``)
and the kernel delivers them to every socket whose error mask matches.
"""

from __future__ import annotations

import select
import socket
import struct

import can
import pytest

from beamrig.protocol import frames as F
from beamrig.protocol.bus import open_bus, receive_filters

from .rig_processes import raw_bus

pytestmark = pytest.mark.socketcan

_CAN_FRAME = struct.Struct("=IB3x8s")  # struct can_frame: can_id, len, pad, data
_EFF_FLAG = 0x80000000
_SFF_MASK = 0x7FF
CAN_ERR_CRTL = 0x004  # linux/can/error.h
CAN_ERR_CRTL_RX_WARNING = 0x04


def _frames_in_kernel_queue(sock: socket.socket, wait_s: float = 1.0) -> list[int]:
    """``can_id`` of every frame the kernel queued on ``sock`` (bypassing python-can)."""
    ids = []
    while select.select([sock], [], [], wait_s)[0]:
        can_id, _, _ = _CAN_FRAME.unpack_from(sock.recv(72))
        ids.append(can_id)
        wait_s = 0.2
    return ids


def test_controller_filters_are_installed_on_the_socket(can_interface):
    wanted = F.consumed_ids(F.Node.CONTROLLER)
    with open_bus(can_interface, filters=receive_filters(F.Node.CONTROLLER)) as bus:
        raw = bus.socket.getsockopt(socket.SOL_CAN_RAW, socket.CAN_RAW_FILTER, 8 * (len(wanted) + 4))
    installed = [struct.unpack_from("=II", raw, offset) for offset in range(0, len(raw), 8)]
    # exact standard-ID match: the mask includes the EFF flag, so extended IDs never match
    assert installed == [(can_id, _SFF_MASK | _EFF_FLAG) for can_id in wanted]


def test_foreign_frames_are_dropped_in_the_kernel(can_interface):
    foreign = [(0x555, False), (0x7FF, False), (F.SYNC.can_id, False),  # SYNC: sent, not consumed
               (F.TIP_SENSOR.can_id, True)]  # TIP_SENSOR's number as an extended ID
    with open_bus(can_interface, filters=receive_filters(F.Node.CONTROLLER)) as controller, \
            raw_bus(can_interface) as sender:
        for can_id, extended in foreign:
            sender.send(can.Message(arbitration_id=can_id, is_extended_id=extended, data=b"\xAA" * 8))
        sender.send(can.Message(arbitration_id=F.TIP_SENSOR.can_id, is_extended_id=False,
                                data=b"\x55" * 8))
        # read the socket itself: anything queued there passed the kernel, not python-can
        assert _frames_in_kernel_queue(controller.socket) == [F.TIP_SENSOR.can_id]
        assert controller.recv(timeout=0.2) is None


def test_error_frames_pass_the_filters(can_interface, is_virtual):
    if not is_virtual:
        pytest.skip("error frames are injected on vcan only")
    with open_bus(can_interface, filters=receive_filters(F.Node.CONTROLLER)) as controller, \
            raw_bus(can_interface) as sender:
        sender.send(can.Message(arbitration_id=CAN_ERR_CRTL, is_error_frame=True, is_extended_id=False,
                                data=bytes([0, CAN_ERR_CRTL_RX_WARNING, 0, 0, 0, 0, 0, 0])))
        msg = controller.recv(timeout=2.0)
    assert msg is not None, "vcan did not deliver the error frame"
    assert msg.is_error_frame
    assert (msg.arbitration_id, msg.data[1]) == (CAN_ERR_CRTL, CAN_ERR_CRTL_RX_WARNING)
