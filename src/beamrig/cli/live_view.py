"""``--live [HOST:]PORT`` of ``control``, ``demo`` and ``replay``: a Foxglove live view.

Not a subcommand: the argument, its check before the run starts, and the lines that
say where to connect (and warn when the server is reachable from other hosts: the
Foxglove WebSocket protocol has no authentication).
"""

from __future__ import annotations

import argparse
import socket
import sys

import dataclasses
from pathlib import Path

from ..log.live_view import LiveAddress, LiveViewError, parse_address, resolve
from ..log.operator import STOP_TOPIC, TOKEN_TOPIC, OperatorAccess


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
    parser.add_argument(
        "--live-token", metavar="FILE", default=None,
        help=f"control/demo: a client must first publish {{\"token\": …}} with FILE's content on "
             f"{TOKEN_TOPIC} before its {STOP_TOPIC} is obeyed (needed on a non-loopback --live)")


def add_tuning_argument(parser: argparse.ArgumentParser) -> None:
    """``--allow-tuning`` (control, demo): the gains bounded by ``rig.tuning`` become
    writable Foxglove parameters."""
    parser.add_argument(
        "--allow-tuning", action="store_true",
        help="with --live: a Foxglove client may set control.c0/c1, observer.c0_tilde and "
             "(control --excite chirp) excite.amplitude_N within rig.tuning's [min, max], applied "
             "at a cycle boundary and logged (off loopback: needs --live-token)")


def _token(path: str) -> str:
    try:
        token = Path(path).read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise LiveViewError(f"--live-token {path}: cannot read it ({getattr(exc, 'strerror', None) or exc})") from exc
    if len(token) < 8:
        raise LiveViewError(f"--live-token {path}: a token has at least 8 characters")
    return token


def live_address(args: argparse.Namespace, operator: bool = False, cfg=None) -> LiveAddress | None:
    """The checked ``--live`` address (a busy port is an error now, not mid-run), announced;
    ``operator``: a run a client may stop (``/operator/stop``, see :mod:`beamrig.log.operator`)."""
    if args.live is None:
        for flag, given in (("--live-token", getattr(args, "live_token", None)),
                            ("--allow-tuning", getattr(args, "allow_tuning", False))):
            if given:
                raise LiveViewError(f"{flag} needs --live [HOST:]PORT")
        return None
    if getattr(args, "live_token", None) and not operator:
        raise LiveViewError("--live-token: only control and demo runs take operator requests")
    address = resolve(args.live)
    if operator:
        address = dataclasses.replace(address, operator=_operator_access(address, args, cfg))
    if not address.loopback:
        print(f"warning: --live {address.host}:{address.port}: the Foxglove WebSocket protocol has "
              "no authentication: anyone who can reach this port sees the run", file=sys.stderr)
    url = address.url
    if address.host in ("0.0.0.0", "::"):  # every interface: name one a client can use
        url = f"ws://127.0.0.1:{address.port} (here), ws://{socket.gethostname()}:{address.port} (elsewhere)"
    access = address.operator
    if access is not None and access.stop:
        print(f"live view: {STOP_TOPIC} stops the run" + (f" after {TOKEN_TOPIC}" if access.token else ""),
              file=sys.stderr)
    print(f"live view: {url} (Foxglove: Open connection > Foxglove WebSocket; layout "
          "docs/foxglove/beamrig-layout.json)", file=sys.stderr)
    return address


def _tuning(address: LiveAddress, cfg, token: str | None, excite: str | None) -> tuple:
    """(name, min, max, value) of each parameter ``rig.tuning`` bounds, for ``--allow-tuning``."""
    from ..rig.excitation import ExcitationSpec
    from ..rig.tuning import offered

    if token is None and not address.loopback:
        raise LiveViewError(f"--allow-tuning on {address.host}:{address.port} needs --live-token FILE "
                            "(the Foxglove protocol has no authentication)")
    tuning = offered(cfg, None if excite is None else ExcitationSpec.parse(excite))
    if not tuning:
        raise LiveViewError("--allow-tuning: the config bounds no gain (set rig.tuning.c0, c1, "
                            "c0_tilde or excite_amplitude_N to [min, max])")
    return tuning


def _operator_access(address: LiveAddress, args: argparse.Namespace, cfg) -> OperatorAccess:
    """Loopback: any client may stop; elsewhere only with ``--live-token`` (no authentication).
    ``--allow-tuning``: the bounded gains are writable parameters."""
    token = _token(args.live_token) if getattr(args, "live_token", None) else None
    tuning = (_tuning(address, cfg, token, getattr(args, "excite", None))
              if getattr(args, "allow_tuning", False) else ())
    if tuning:
        print("live view: tunable " + ", ".join(f"{n} in [{lo:g}, {hi:g}]" for n, lo, hi, _ in tuning),
              file=sys.stderr)
    if token is None and not address.loopback:
        print(f"warning: --live {address.host}:{address.port}: {STOP_TOPIC} is not offered "
              "(the stop from the screen needs --live-token FILE off this host)", file=sys.stderr)
        return OperatorAccess(stop=False)
    return OperatorAccess(stop=True, token=token, tuning=tuning)
