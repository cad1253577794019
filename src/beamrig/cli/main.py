"""``beamrig`` entry point: one module per subcommand, errors become ``error: …``.

Each module in :mod:`beamrig.cli` listed in ``SUBCOMMANDS`` provides
``add_subparser(subparsers)``, which registers its parser and sets ``func``.

Exit status: 0 done, 1 a run that failed (a live fault, a diverged simulation),
2 a bad input (config, argument, file, bus), 3 an internal error (a bug: please
report it with the ``--debug`` traceback), 130 interrupted, 141 the output pipe closed
(``beamrig log info LOG | head``: quietly, as a SIGPIPE death).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .. import __version__
from ..errors import BeamrigError

SUBCOMMANDS = ("simulate", "modes", "tune", "kernel", "control", "plant", "demo", "replay", "log", "sweep",
               "identify", "report", "robustness", "config")
INTERNAL_ERROR = 3
#: Most characters of an unexpected exception's message shown.
MESSAGE_CHARS = 300


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``error: beamrig plant: …``, exit 2)."""

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {_one_line(message)} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="beamrig",
        description="Passivity-based boundary control of a flexible shear beam on a CAN rig.",
    )
    parser.add_argument("--version", action="version", version=f"beamrig {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    subparsers = parser.add_subparsers(title="subcommands", dest="subcommand", metavar="COMMAND")
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__package__}.{name}").add_subparser(subparsers)
    return parser


def _one_line(exc: BaseException | str) -> str:
    return " ".join(str(exc).split())


def _internal_error(exc: Exception) -> int:
    message = _one_line(exc)
    if len(message) > MESSAGE_CHARS:
        message = message[: MESSAGE_CHARS - 1] + "…"
    print(f"error: internal error: {type(exc).__name__}: {message} "
          "(run with --debug for the traceback)", file=sys.stderr)
    return INTERNAL_ERROR


#: The exit status of a command whose output pipe closed (a SIGPIPE death's, 128 + 13).
CLOSED_PIPE = 141


def _flushed(status: int) -> int:
    sys.stdout.flush()  # a closed pipe shows here, inside main, not at interpreter exit
    return status


def _closed_pipe() -> int:
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())  # the interpreter's last flush must not fail again
    os.close(devnull)
    return CLOSED_PIPE


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        parser = build_parser()
    except Exception as exc:  # a subcommand module that does not import: a bug
        if "--debug" in argv:
            raise
        return _internal_error(exc)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return _flushed(int(args.func(args) or 0))
    except BrokenPipeError:  # `beamrig log info LOG | head`: the reader is gone, say nothing
        return _closed_pipe()
    except (BeamrigError, OSError) as exc:
        if args.debug:
            raise
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return getattr(exc, "exit_status", 2)
    except KeyboardInterrupt:
        if args.debug:
            raise
        print("error: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: one line, a distinct status, the traceback on --debug
        if args.debug:
            raise
        return _internal_error(exc)


if __name__ == "__main__":
    sys.exit(main())
