"""``beamrig`` entry point: one module per subcommand, errors become ``error: …``.

Each module in :mod:`beamrig.cli` listed in ``SUBCOMMANDS`` provides
``add_subparser(subparsers)``, which registers its parser and sets ``func``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .. import __version__
from ..errors import BeamrigError

SUBCOMMANDS = ("simulate", "modes", "kernel", "control", "plant", "demo", "replay", "log")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="beamrig",
        description="Passivity-based boundary control of a flexible shear beam on a CAN rig.",
    )
    parser.add_argument("--version", action="version", version=f"beamrig {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    subparsers = parser.add_subparsers(title="subcommands", dest="subcommand", metavar="COMMAND")
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"{__package__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__package__}.{name}":
                continue  # subcommand not built yet
            raise
        module.add_subparser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (BeamrigError, OSError) as exc:
        if args.debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if args.debug:
            raise
        print("error: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
