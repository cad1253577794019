"""The SocketCAN suite: a real SocketCAN interface (default vcan0) or a skip.

``--bus NAME`` (tests/conftest.py) points the suite at another SocketCAN
interface (``vcan1``, ``can0``, ``socketcan:can0``).  The interface must exist
and be up; otherwise every test here is skipped with the reason, or fails when
``BEAMRIG_REQUIRE_SOCKETCAN=1`` (CI inside the VM, where a missing vcan0 is a bug).
Nothing heavy is imported here, so the skip costs nothing on hosts without CAN.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

DEFAULT_INTERFACE = "vcan0"
_ARPHRD_CAN = 280  # /sys/class/net/IFACE/type of every CAN interface
_IFF_UP = 0x1
_SOCKETCAN_SPEC = re.compile(r"(?:socketcan:)?(v?can\d+)")


def interface_name(bus_option: str | None) -> str | None:
    """The SocketCAN interface a ``--bus`` value names (None: not SocketCAN)."""
    if bus_option is None:
        return DEFAULT_INTERFACE
    match = _SOCKETCAN_SPEC.fullmatch(bus_option.strip())
    return match.group(1) if match else None


def unavailable_because(iface: str) -> str | None:
    """Why ``iface`` cannot carry the suite, or None when it is an up CAN interface."""
    sysfs = Path("/sys/class/net") / iface
    if not sysfs.exists():
        return f"no SocketCAN interface {iface} (create it: sudo tools/vcan-up, or run through tools/vcan-vm)"
    if int((sysfs / "type").read_text()) != _ARPHRD_CAN:
        return f"{iface} is not a CAN interface"
    if not int((sysfs / "flags").read_text(), 16) & _IFF_UP:
        return f"{iface} is down (ip link set up {iface})"
    return None


@pytest.fixture(scope="session")
def can_interface(request) -> str:
    """The SocketCAN interface under test; skips (or fails, if required) when unusable."""
    bus = request.config.getoption("--bus")
    iface = interface_name(bus)
    reason = (f"--bus {bus} is not a SocketCAN interface" if iface is None
              else unavailable_because(iface))
    if reason is not None:
        if os.environ.get("BEAMRIG_REQUIRE_SOCKETCAN") == "1":
            pytest.fail(f"BEAMRIG_REQUIRE_SOCKETCAN=1 but {reason}", pytrace=False)
        pytest.skip(reason)
    return iface


@pytest.fixture(autouse=True)
def _needs_socketcan(can_interface) -> None:
    """Every test in this folder needs the interface."""


@pytest.fixture(scope="session")
def is_virtual(can_interface) -> bool:
    """vcan: no controller, no bit rate, and injected error frames harm nobody."""
    return can_interface.startswith("vcan")


@pytest.fixture(scope="session")
def can_admin() -> bool:
    """Whether this process may change links (ip link set … down/up)."""
    return os.geteuid() == 0
