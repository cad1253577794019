"""A minimal Foxglove WebSocket client (subprotocol ``foxglove.sdk.v1``) on ``websockets``.

Server → client: JSON text ops (``serverInfo``, ``advertise``, …) and binary frames;
opcode 0x01 is a message: ``<B I Q`` = opcode, subscription id, log time [ns], then
the payload (the channel's message encoding, here exactly the MCAP record's bytes).
"""

from __future__ import annotations

import json
import struct
import time
from dataclasses import dataclass, field

#: What foxglove-sdk 0.30 accepts (``beamrig.log.live_view.SUBPROTOCOLS``); the legacy
#: ``foxglove.websocket.v1`` alone is refused, so offering it here would prove nothing.
SUBPROTOCOLS = ("foxglove.sdk.v1",)
_MESSAGE = struct.Struct("<BIQ")


@dataclass
class Received:
    server_info: dict | None = None
    channels: dict[str, dict] = field(default_factory=dict)  #: topic → advertised channel
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)  #: topic → (log time, payload)
    ops: list[dict] = field(default_factory=list)  #: every other JSON op (parameterValues, status …)


def connect(url: str, timeout_s: float = 30.0):
    """Open a connection, retrying until the server listens (it starts with the run)."""
    from websockets.sync.client import connect as ws_connect

    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return ws_connect(url, subprotocols=list(SUBPROTOCOLS), max_size=None, open_timeout=5)
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


def handshake(ws, topics: tuple[str, ...], got: Received, timeout_s: float = 30.0) -> None:
    """Read serverInfo and advertisements until ``topics`` are advertised, subscribe to them."""
    deadline = time.monotonic() + timeout_s
    while got.server_info is None or not set(topics) <= set(got.channels):
        _handle(ws.recv(timeout=max(0.1, deadline - time.monotonic())), got, {})
    subs = [{"id": i, "channelId": got.channels[t]["id"]} for i, t in enumerate(topics)]
    ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
    got.subscriptions = {i: t for i, t in enumerate(topics)}


def publish(ws, channel_id: int, topic: str, message: dict) -> None:
    """Advertise client channel ``channel_id`` on ``topic`` (JSON) and send ``message`` on it
    (binary opcode 0x01: channel id, then the payload), as Foxglove's Publish panel does."""
    ws.send(json.dumps({"op": "advertise", "channels": [
        {"id": channel_id, "topic": topic, "encoding": "json", "schemaName": "beamrig.Operator"}]}))
    ws.send(struct.pack("<BI", 0x01, channel_id) + json.dumps(message).encode())


def parameters(ws, got: Received, op: dict, timeout_s: float = 30.0) -> list[dict]:
    """Send a ``getParameters``/``setParameters`` op (with an ``id``), return the server's
    ``parameterValues`` answer to it (as Foxglove's parameter panel does)."""
    ws.send(json.dumps(op))
    receive(ws, got, lambda g: any(m.get("op") == "parameterValues" and m.get("id") == op["id"]
                                   for m in g.ops), timeout_s=timeout_s)
    answers = [m for m in got.ops if m.get("op") == "parameterValues" and m.get("id") == op["id"]]
    assert answers, f"no parameterValues for {op}"
    return answers[-1]["parameters"]


def receive(ws, got: Received, until, timeout_s: float = 60.0) -> None:
    """Collect messages until ``until(got)`` is true or the server closes."""
    from websockets.exceptions import ConnectionClosed

    deadline = time.monotonic() + timeout_s
    while not until(got) and time.monotonic() < deadline:
        try:
            data = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        except (ConnectionClosed, TimeoutError):
            return
        _handle(data, got, got.subscriptions)


def _handle(data, got: Received, subscriptions: dict[int, str]) -> None:
    if isinstance(data, str):
        msg = json.loads(data)
        if msg.get("op") == "serverInfo":
            got.server_info = msg
        elif msg.get("op") == "advertise":
            for ch in msg["channels"]:
                got.channels[ch["topic"]] = ch
        else:
            got.ops.append(msg)
        return
    if data[0] == 0x01:
        _, sub, log_time = _MESSAGE.unpack_from(data)
        got.messages.setdefault(subscriptions[sub], []).append((log_time, bytes(data[_MESSAGE.size:])))


def main(argv: list[str] | None = None) -> int:
    """``python -m tests.live.client URL [--stall]``: subscribe to every channel, say
    ``subscribed``, then read until the server closes (print the count) or, with
    ``--stall``, never read again (a stalled client; the tiny receive buffer fills)."""
    import argparse
    import socket
    import sys

    from beamrig.log.schema import TOPICS

    ap = argparse.ArgumentParser()
    ap.add_argument("url")
    ap.add_argument("--stall", action="store_true")
    args = ap.parse_args(argv)
    got = Received()
    with connect(args.url, timeout_s=120) as ws:
        if args.stall:
            ws.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        handshake(ws, tuple(t.topic for t in TOPICS), got, timeout_s=120)
        print("subscribed", flush=True)
        if args.stall:
            sys.stdin.read()  # until the parent closes our stdin
            return 0
        receive(ws, got, lambda g: False, timeout_s=3600)
    print(sum(len(m) for m in got.messages.values()), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
