"""``beamrig report LOG [-o FILE.html]``: one self-contained HTML page of a run."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "report", help="a run's report: one self-contained HTML page from its log",
        description="Summary, events, timing, frame counters and figures of a run log, "
                    "in one HTML file with the figures embedded (no network needed to view it).")
    parser.add_argument("log", metavar="LOG", help="a beamrig MCAP log")
    parser.add_argument("-o", "--output", metavar="FILE.html",
                        help="output page (default: LOG with the suffix .html)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing output")
    parser.set_defaults(func=run)


def report_path(log: str | Path) -> Path:
    """Where the report of ``log`` goes by default: next to it, ``.html``."""
    return Path(log).with_suffix(".html")


def run(args: argparse.Namespace) -> int:
    from ..errors import LogFormatError
    from ..log.reader import read_log
    from ..report import write_report

    if not Path(args.log).is_file():
        raise LogFormatError(f"{args.log}: no such log file")
    contents = read_log(args.log)
    if not len(contents.steps):
        reason = f" ({contents.stopped_because})" if contents.stopped_because else ""
        raise LogFormatError(f"{args.log}: no /step records{reason}: nothing to report")
    if not contents.clean:
        print(f"warning: {args.log}: {contents.stopped_because or 'not closed cleanly'}; "
              f"the report covers the {len(contents.steps)} complete steps", file=sys.stderr)
    out = write_report(contents, args.output or report_path(args.log), overwrite=args.force)
    print(out)
    return 0
