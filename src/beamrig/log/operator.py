"""The operator's stop from the live view: ``/operator/stop``, guarded by a token.

A Foxglove client (the shipped layout's *Stop run* button, a Publish panel) publishes
any JSON message on the client channel ``/operator/stop``; the live server (in the
log's writer process) checks the client may, logs the request as an ``/events`` entry
and tells the controller's process, whose main thread stops the run exactly as Ctrl-C
does (zero force, DISABLE, log closed, exit 0).  The loop thread never sees a client.

Who may stop: on a loopback ``--live`` address without ``--live-token`` every client
(only this host can connect); with ``--live-token FILE`` only a client that first
published ``{"token": "…"}`` with the file's content on ``/operator/token``; on any
other address without a token nobody (the stop is not offered: the protocol has no
authentication).  A refused request is logged too.

The SDK tells a callback only its client id, not the client's address, so each entry
names the client id and the TCP peers connected to the server's port at that moment
(read from ``/proc/net/tcp{,6}``; one client connected: that is its address).
"""

from __future__ import annotations

import hmac
import ipaddress
import json
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

STOP_TOPIC = "/operator/stop"
TOKEN_TOPIC = "/operator/token"
_ESTABLISHED = "01"


@dataclass(frozen=True)
class OperatorAccess:
    """What the live view lets a client do to the run (picklable: it crosses ``spawn``)."""

    stop: bool = False  #: ``/operator/stop`` is offered
    token: str | None = None  #: a client must present this first (None: none needed)
    #: writable Foxglove parameters (``--allow-tuning``): (name, min, max, value at start)
    tuning: tuple[tuple[str, float, float, float], ...] = ()


def connected_peers(port: int, proc: str | Path = "/proc/net") -> list[str]:
    """``host:port`` of every TCP peer connected to local ``port`` (Linux; [] elsewhere)."""
    peers = []
    for name in ("tcp", "tcp6"):
        try:
            lines = (Path(proc) / name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            parts = line.split()
            if len(parts) < 4 or parts[3] != _ESTABLISHED:
                continue
            local, remote = parts[1], parts[2]
            if int(local.rsplit(":", 1)[1], 16) != port:
                continue
            addr_hex, port_hex = remote.rsplit(":", 1)
            raw = bytes.fromhex(addr_hex)
            # /proc prints each 32-bit word in host (little-endian) order
            raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
            addr = ipaddress.ip_address(raw)
            if isinstance(addr, ipaddress.IPv6Address) and addr.ipv4_mapped:
                addr = addr.ipv4_mapped
            host = f"[{addr}]" if addr.version == 6 else str(addr)
            peers.append(f"{host}:{int(port_hex, 16)}")
    return sorted(set(peers))


class OperatorGate:
    """The server side of the operator channels and parameters (called on the SDK's threads).

    ``report(kind, who, message)`` receives every decision: ``kind`` is ``stop`` or
    ``tune`` (granted; ``tune``'s message is ``NAME VALUE``), ``refused`` or ``token``;
    ``who`` names the client (id and peers).
    """

    def __init__(self, access: OperatorAccess, port: Callable[[], int],
                 report: Callable[[str, str, str], None]) -> None:
        self.access = access
        self._port = port
        self._report = report
        self._lock = threading.Lock()  # SDK threads only: the loop is in another process
        self._topics: dict[tuple[int, int], str] = {}  # (client id, client channel id) → topic
        self._authorised: set[int] = set()
        self._bounds = {name: (lo, hi) for name, lo, hi, _ in access.tuning}
        self.values = {name: value for name, _, _, value in access.tuning}  #: as last granted

    def who(self, client_id: int) -> str:
        peers = connected_peers(self._port())
        return f"client {client_id} (connected: {', '.join(peers) or 'unknown'})"

    def advertised(self, client_id: int, channel_id: int, topic: str) -> None:
        with self._lock:
            self._topics[(client_id, channel_id)] = topic

    def unadvertised(self, client_id: int, channel_id: int) -> None:
        with self._lock:
            self._topics.pop((client_id, channel_id), None)

    def message(self, client_id: int, channel_id: int, data: bytes) -> None:
        with self._lock:
            topic = self._topics.get((client_id, channel_id))
        if topic == TOKEN_TOPIC:
            self._token(client_id, data)
        elif topic == STOP_TOPIC:
            self._stop(client_id)

    def _token(self, client_id: int, data: bytes) -> None:
        try:
            given = json.loads(data).get("token", "")
        except (ValueError, AttributeError, UnicodeDecodeError):
            given = ""
        expected = self.access.token
        ok = (expected is not None and isinstance(given, str)
              and hmac.compare_digest(given.encode(), expected.encode()))
        if ok:
            with self._lock:
                self._authorised.add(client_id)
        self._report("token", self.who(client_id), "token accepted" if ok else "wrong token")

    def get_parameters(self, names: list[str]) -> list[tuple[str, float]]:
        """The tunable parameters' current values (all of them for an empty ``names``)."""
        with self._lock:
            return [(n, v) for n, v in self.values.items() if not names or n in names]

    def set_parameters(self, client_id: int, requested: list[tuple[str, object]]) -> list[tuple[str, float]]:
        """Grant each request that names a tunable parameter, holds a finite number within
        its bounds and comes from an allowed client; report each; the values afterwards."""
        for name, value in requested:
            with self._lock:
                allowed = self.access.token is None or client_id in self._authorised
            bounds = self._bounds.get(name)
            number = value if isinstance(value, (int, float)) and not isinstance(value, bool) else None
            if bounds is None:
                reason = "not a tunable parameter (rig.tuning bounds it)"
            elif not allowed:
                reason = "no valid token presented"
            elif number is None or not bounds[0] <= float(number) <= bounds[1]:
                reason = f"{value!r} is outside [{bounds[0]:g}, {bounds[1]:g}]"
            else:
                with self._lock:
                    self.values[name] = float(number)
                self._report("tune", self.who(client_id), f"{name} {float(number)!r}")
                continue
            self._report("refused", self.who(client_id), f"set {name} = {value!r} refused: {reason}")
        return self.get_parameters([n for n, _ in requested])

    def _stop(self, client_id: int) -> None:
        with self._lock:
            allowed = self.access.stop and (self.access.token is None or client_id in self._authorised)
        if allowed:
            self._report("stop", self.who(client_id), "stop requested from the live view")
        else:
            reason = "no valid token presented" if self.access.stop else "the stop is not offered"
            self._report("refused", self.who(client_id), f"stop refused: {reason}")
