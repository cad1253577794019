"""``--live [HOST:]PORT`` of ``control``, ``demo`` and ``replay``: a Foxglove live view.

Not a subcommand: the argument, its check before the run starts, and the lines that
say where to connect (and warn when the server is reachable from other hosts: the
Foxglove WebSocket protocol has no authentication).
"""

from __future__ import annotations

import argparse
import socket
import sys

from ..log.live_view import LiveAddress, LiveViewError, parse_address, resolve


def _address(text: str) -> LiveAddress:
    try:
        return parse_address(text)
    except LiveViewError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix(f"--live {text!r}: ")) from exc


def add_live_view_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--live", type=_address, default=None, metavar="[HOST:]PORT",
        help="serve the run to Foxglove over WebSocket (the log's channels; host 127.0.0.1 "
             "unless given; port 0: any free port; no authentication)")


def live_address(args: argparse.Namespace) -> LiveAddress | None:
    """The checked ``--live`` address (a busy port is an error now, not mid-run), announced."""
    if args.live is None:
        return None
    address = resolve(args.live)
    if not address.loopback:
        print(f"warning: --live {address.host}:{address.port}: the Foxglove WebSocket protocol has "
              "no authentication: anyone who can reach this port sees the run", file=sys.stderr)
    url = address.url
    if address.host in ("0.0.0.0", "::"):  # every interface: name one a client can use
        url = f"ws://127.0.0.1:{address.port} (here), ws://{socket.gethostname()}:{address.port} (elsewhere)"
    print(f"live view: {url} (Foxglove: Open connection > Foxglove WebSocket; layout "
          "docs/foxglove/beamrig-layout.json)", file=sys.stderr)
    return address
