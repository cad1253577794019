"""Shared plumbing of the live subcommands (control, plant, demo): signals, log paths, status."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import time
from pathlib import Path

from .common import add_set_argument, positive

DEFAULT_RIG_CONFIG = "embedded:paper-observer"


def add_live_arguments(parser) -> None:
    parser.add_argument("--bus", required=True,
                        help="can0 / vcan0 (SocketCAN), virtual:NAME, udp_multicast[:PORT], "
                             "or INTERFACE:CHANNEL for any python-can interface")
    parser.add_argument("--bitrate", type=int, default=None, metavar="BIT/S",
                        help="bit rate for interfaces that set it (pcan, kvaser, slcan, …); "
                             "SocketCAN: set it with ip link (README)")
    parser.add_argument("--fd", action="store_true", help="open the bus in CAN FD mode")
    parser.add_argument("--config", default=DEFAULT_RIG_CONFIG,
                        help=f"config YAML or embedded:NAME (default {DEFAULT_RIG_CONFIG})")
    add_set_argument(parser)
    parser.add_argument("--rate", type=positive, default=None, metavar="HZ",
                        help="loop rate (default: rig.rate_hz of the config)")
    parser.add_argument("--duration", type=positive, default=None, metavar="S",
                        help="run time in seconds (default: until Ctrl-C)")


def add_drive_argument(parser) -> None:
    parser.add_argument("--drive", choices=("beamrig", "cia402"), default=None,
                        help="stage drive: beamrig (native frames) or cia402 (CANopen CST; "
                             "= --set rig.drive=…; default: rig.drive of the config)")


def drive_sets(args) -> list[str]:
    """``--drive`` as a ``--set`` item (applied last, so it wins)."""
    return [] if getattr(args, "drive", None) is None else [f"rig.drive={args.drive}"]


def bus_options(args) -> dict:
    """open_bus keyword arguments from --bitrate / --fd."""
    return {"bitrate": args.bitrate, "fd": args.fd}


def log_path(spec: str | None) -> Path | None:
    """``--log FILE|DIR``: a directory (existing, or ending in /) gets a timestamped file."""
    if spec is None:
        return None
    path = Path(spec)
    if spec.endswith("/") or path.is_dir():
        path.mkdir(parents=True, exist_ok=True)
        return fresh_log_name(path, "beamrig")
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def fresh_log_name(directory: Path, prefix: str) -> Path:
    """``PREFIX-<time>.mcap`` in ``directory``, with ``-2``, ``-3``… when runs start within
    one second (a directory's fresh name must never collide with an earlier log)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    candidate = directory / f"{prefix}-{stamp}.mcap"
    n = 1
    while candidate.exists():
        n += 1
        candidate = directory / f"{prefix}-{stamp}-{n}.mcap"
    return candidate


class StopRequest:
    """A stop asked for by a signal, possibly before the node that must stop exists.

    Install it with :func:`stop_on_signals` first thing in a live command; :meth:`attach`
    each node's ``stop`` once it is built (a request that came earlier stops it at once).

    While nothing is attached (start-up, JIT, figures), a signal raises
    :class:`KeyboardInterrupt` instead when ``interrupt`` is set: nothing needs a safe
    stop yet, and waiting 15 s for a compile to finish is not honouring Ctrl-C.
    """

    def __init__(self, interrupt: bool = False) -> None:
        self._event = threading.Event()
        self._targets: list = []
        self.interrupt = interrupt

    def __call__(self) -> None:
        self._event.set()
        if self.interrupt and not self._targets:
            raise KeyboardInterrupt
        for stop in list(self._targets):
            stop()

    def attach(self, stop) -> None:
        self._targets.append(stop)
        if self._event.is_set():
            stop()

    def detach_all(self) -> None:
        self._targets.clear()

    def detach(self, stop) -> None:
        """The node has stopped: a later signal is the command's again (see ``interrupt``)."""
        if stop in self._targets:
            self._targets.remove(stop)

    @property
    def requested(self) -> bool:
        return self._event.is_set()


@contextlib.contextmanager
def stop_on_signals(stop):
    """SIGINT/SIGTERM call ``stop()`` (a safe stop) instead of raising; restored after."""
    previous = {}

    def handler(signum, frame):
        stop()

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def run_in_thread(target, name: str) -> tuple[threading.Thread, dict]:
    """Run ``target()`` in a thread; the dict receives ``result`` or ``error``."""
    box: dict = {}

    def body():
        try:
            box["result"] = target()
        except BaseException as exc:  # re-raised in the main thread
            box["error"] = exc

    thread = threading.Thread(target=body, name=name, daemon=True)
    thread.start()
    return thread, box


def wait_with_status(thread: threading.Thread, status_line, refresh_s: float = 0.3,
                     tick=None) -> None:
    """Join ``thread``, refreshing ``status_line()`` on a TTY a few times a second
    (and calling ``tick()``, if given, as often: the live view's operator requests)."""
    tty = sys.stderr.isatty()
    while thread.is_alive():
        thread.join(refresh_s)
        if tick is not None:
            tick()
        if tty and thread.is_alive():
            sys.stderr.write("\r" + status_line() + "\x1b[K")
            sys.stderr.flush()
    if tty:
        sys.stderr.write("\r\x1b[K")
