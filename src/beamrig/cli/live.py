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
    parser.add_argument("--config", default=None,
                        help=f"config YAML or embedded:NAME (required on a hardware bus; on virtual:, "
                             f"udp_multicast and vcan* the default is {DEFAULT_RIG_CONFIG})")
    add_set_argument(parser)
    parser.add_argument("--rate", type=positive, default=None, metavar="HZ",
                        help="loop rate (default: rig.rate_hz of the config)")
    parser.add_argument("--duration", type=positive, default=None, metavar="S",
                        help="run time in seconds (default: until Ctrl-C)")


def rig_config_path(args) -> str:
    """``--config``, or the simulation default on a bus without hardware; on any other bus a
    config is required (refused before the bus is opened: no paper defaults on a real stage)."""
    from ..errors import BeamrigError
    from ..protocol.bus import is_simulated

    if args.config is not None:
        return str(args.config)
    if is_simulated(args.bus):
        return DEFAULT_RIG_CONFIG
    raise BeamrigError(f"--config is required on bus {args.bus} (a hardware bus: beamrig does not run "
                       f"{DEFAULT_RIG_CONFIG}'s limits and initial shape on a real stage; the defaults "
                       "apply on virtual:, udp_multicast and vcan* only)")


def refuse_default_limits(cfg, args) -> None:
    """On a hardware bus a ``model.physical`` config must give its safety limits in SI: one
    that took an SI default (``config.LIMIT_DEFAULTS``) is refused before the bus is opened,
    naming each key (exit 2); on a simulated bus the start report warns instead."""
    from .. import config
    from ..errors import ConfigError
    from ..protocol.bus import is_simulated

    lines = config.si_default_warnings(cfg)
    if lines and not is_simulated(args.bus):
        raise ConfigError(cfg.si_defaults[0], f"{'; '.join(lines)}: on bus {args.bus} (a hardware bus) give "
                                              "the stage's limits in the config: no default moves a real stage")


def default_log(args) -> str | None:
    """``--log``; on a hardware bus without ``--log`` or ``--no-log``, the ``runs/`` directory
    (every bench run is logged unless a person says otherwise)."""
    from ..protocol.bus import is_simulated

    if args.log is not None or getattr(args, "no_log", False) or is_simulated(args.bus):
        return None if getattr(args, "no_log", False) else args.log
    return DEFAULT_LOG_DIR


#: Where a bench run's log goes by default (``control`` on a hardware bus, no ``--log``).
DEFAULT_LOG_DIR = "runs/"


def add_drive_argument(parser) -> None:
    from ..drives import DRIVE_KINDS

    kinds = "; ".join(f"{kind.name}: {kind.help}" for kind in DRIVE_KINDS.values())
    parser.add_argument("--drive", choices=tuple(DRIVE_KINDS), default=None,
                        help=f"stage drive ({kinds}; = --set rig.drive=…; default: rig.drive of the config)")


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


def watch_with_status(thread: threading.Thread, node, tick=None) -> None:
    """Wait for a controller's loop thread with its status line (``run_controller``'s ``watch``)."""
    wait_with_status(thread, lambda: _status_line(node), tick=tick)


def _status_line(node) -> str:
    st = node.status
    return (f"{st.phase.name.lower():<8} cycle {st.cycle:>7}  {node.rate_hz:g} Hz  "
            f"late p99 {node.stats.recent_percentile('lateness_us', 99):7.1f} us  "
            f"U {st.u_n:+9.4f} N  V^ {st.v_hat:.3e}  lost {st.frames_lost}")
