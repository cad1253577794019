"""Turn a ``--bus`` string into an open python-can bus.

Accepted forms:

``can0``, ``vcan0`` (any ``canN``/``vcanN``), ``socketcan:NAME``
    SocketCAN network interface.  The bit rate is a property of the link
    (``ip link set can0 type can bitrate 1000000``); python-can cannot set it.
``virtual:NAME``
    python-can's in-process virtual bus; buses with the same NAME are connected.
``udp_multicast`` / ``udp_multicast:PORT``
    Frames over UDP to the interface-local IPv6 group :data:`UDP_GROUP` (loopback
    only, crosses processes).  Every bus on the same port joins: use a unique port
    per run or test.  It always hands a node its own frames back, so filter by the
    IDs the node consumes (:func:`receive_filters`).
``INTERFACE:CHANNEL``
    Any python-can interface (``pcan:PCAN_USBBUS1``, ``kvaser:0``,
    ``slcan:/dev/ttyACM0`` …); ``bitrate`` is passed to it.

Filters are handed to python-can, which applies them in the kernel on SocketCAN
(and in hardware or in Python elsewhere).
"""

from __future__ import annotations

import re
from typing import Any
from collections.abc import Iterable, Sequence

import can
from can.typechecking import CanFilter

from ..errors import ProtocolError
from . import frames

#: Interface-local (ff11::/16: never leaves the host) IPv6 multicast group.
UDP_GROUP = "ff11:7079:7468:6f6e:6465:6d6f:6d63:6173"
UDP_DEFAULT_PORT = 43113
VIRTUAL_DEFAULT_CHANNEL = "beamrig"
_SOCKETCAN_NAME = re.compile(r"v?can\d+")
_STANDARD_MASK = 0x7FF

def filters_for(can_ids: Iterable[int]) -> list[CanFilter]:
    """Exact-match standard-ID filters, one per ID."""
    return [{"can_id": can_id, "can_mask": _STANDARD_MASK, "extended": False}
            for can_id in sorted(set(can_ids))]


def receive_filters(node: frames.Node) -> list[CanFilter]:
    """Filters for the frames ``node`` consumes (never the ones it sends itself)."""
    return filters_for(frames.consumed_ids(node))


#: Every ID of the protocol: the default, so foreign traffic never reaches Python.
PROTOCOL_FILTERS: tuple[CanFilter, ...] = tuple(filters_for(frames.BY_ID))


def parse_bus_spec(spec: str) -> tuple[str, dict[str, Any]]:
    """Split a ``--bus`` string into a python-can interface name and its arguments.

    Raises
    ------
    ProtocolError
        If the string matches none of the accepted forms.
    """
    spec = spec.strip()
    if _SOCKETCAN_NAME.fullmatch(spec):
        return "socketcan", {"channel": spec}
    interface, sep, channel = spec.partition(":")
    if interface == "udp_multicast":
        port = UDP_DEFAULT_PORT
        if sep:
            try:
                port = int(channel)
            except ValueError:
                port = -1
            if not 1 <= port <= 65535:
                raise ProtocolError(f"bus {spec!r}: udp_multicast port must be 1..65535, got {channel!r}")
        return "udp_multicast", {"channel": UDP_GROUP, "port": port}
    if interface == "virtual":
        return "virtual", {"channel": channel or VIRTUAL_DEFAULT_CHANNEL}
    if sep and channel and interface in can.interfaces.VALID_INTERFACES:
        return interface, {"channel": channel}
    raise ProtocolError(
        f"bus {spec!r}: expected canN, vcanN, virtual:NAME, udp_multicast[:PORT] or "
        f"INTERFACE:CHANNEL with INTERFACE one of {', '.join(sorted(can.interfaces.VALID_INTERFACES))}")


def is_simulated(spec: str) -> bool:
    """A bus with no hardware on it: ``virtual:…``, ``udp_multicast…`` or a SocketCAN
    ``vcan*`` (also as ``socketcan:vcan0``).  Any other bus may move a real stage."""
    interface, channel = parse_bus_spec(spec)
    if interface in ("virtual", "udp_multicast"):
        return True
    return interface == "socketcan" and str(channel["channel"]).startswith("vcan")


def open_bus(spec: str, *, fd: bool = False, bitrate: int | None = None,
             data_bitrate: int | None = None, receive_own_messages: bool = False,
             filters: Sequence[CanFilter] | None = PROTOCOL_FILTERS) -> can.BusABC:
    """Open the bus a ``--bus`` string names.

    Parameters
    ----------
    spec
        See the module docstring.
    fd
        Allow CAN FD frames (beamrig's own frames are classic either way).
    bitrate, data_bitrate
        Passed to interfaces that configure the controller (not SocketCAN,
        virtual or udp_multicast, where they are ignored).
    receive_own_messages
        Echo sent frames back to this bus.  udp_multicast always does.
    filters
        python-can ``can_filters``; default: every protocol ID.  None: no filtering.

    Returns
    -------
    can.BusABC
        Use it as a context manager; ``shutdown()`` is idempotent.

    Raises
    ------
    ProtocolError
        ``no CAN interface 'can0' (socketcan: …)`` when the interface or channel
        cannot be opened, or when ``spec`` is malformed.
    """
    interface, kwargs = parse_bus_spec(spec)
    kwargs["can_filters"] = None if filters is None else list(filters)
    if interface == "virtual":
        kwargs["receive_own_messages"] = receive_own_messages
        kwargs["protocol"] = can.CanProtocol.CAN_FD if fd else can.CanProtocol.CAN_20
    elif interface == "udp_multicast":
        kwargs["fd"] = fd  # python-can's default is True
    else:
        kwargs["receive_own_messages"] = receive_own_messages
        kwargs["fd"] = fd
        if interface != "socketcan":
            if bitrate is not None:
                kwargs["bitrate"] = bitrate
            if data_bitrate is not None:
                kwargs["data_bitrate"] = data_bitrate
    try:
        return can.Bus(interface=interface, **kwargs)
    except Exception as exc:  # noqa: BLE001 - drivers raise anything (kvaser: NameError without its library)
        raise ProtocolError(f"no CAN interface {spec!r} ({interface}: "
                            f"{str(exc) or type(exc).__name__})") from exc


def frame_message(arbitration_id: int, data: bytes) -> can.Message:
    """A classic standard-ID :class:`can.Message` for one of our frames."""
    return can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False)
