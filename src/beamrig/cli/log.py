"""``beamrig log info|recover|export``: inspect, repair and export MCAP run logs."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import print_json, print_table


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "log", help="inspect, recover and export MCAP run logs",
        description="Inspect, recover and export beamrig MCAP logs (complete or truncated).")
    actions = parser.add_subparsers(title="actions", dest="log_action", metavar="ACTION",
                                    required=True)

    info = actions.add_parser("info", help="channels, counts, duration, events, clean close",
                              description="Summarise a log, complete or truncated.")
    info.add_argument("file", metavar="FILE")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.set_defaults(func=run_info)

    recover = actions.add_parser("recover", help="rewrite a truncated log into an indexed one",
                                 description="Copy every complete record of FILE into OUT, "
                                             "with index and summary.")
    recover.add_argument("file", metavar="FILE")
    recover.add_argument("-o", "--output", required=True, metavar="OUT",
                         help="the recovered log (never FILE itself, nor a link to it)")
    recover.add_argument("--force", action="store_true", help="overwrite an existing OUT")
    recover.set_defaults(func=run_recover)

    export = actions.add_parser("export", help="export signals (csv, mat, parquet) or raw frames "
                                               "(candump, asc)",
                                description="csv: one row per /step record; candump / asc: "
                                            "/can/rx and /can/tx frames in time order; mat: one "
                                            "MATLAB struct per channel (units in the field names); "
                                            "parquet: the /step table (needs pyarrow: the "
                                            "'parquet' extra).")
    export.add_argument("file", metavar="FILE")
    export.add_argument("--format", required=True, choices=("csv", "candump", "asc", "mat", "parquet"))
    export.add_argument("-o", "--output", metavar="OUT",
                        help="output file (default: FILE with .csv, .log, .asc, .mat or .parquet)")
    export.add_argument("--channel", type=_channel, default=1, metavar="N",
                        help="asc: the channel number of every frame (default 1)")
    export.add_argument("--interface", type=_interface, default="can0", metavar="NAME",
                        help="candump: the interface name of every frame (default can0, "
                             "at most 15 characters)")
    export.add_argument("--force", action="store_true", help="overwrite an existing OUT")
    export.set_defaults(func=run_export)


def _channel(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: a channel number is an integer >= 1")
    return value


def _interface(text: str) -> str:
    from ..log.export import check_interface

    try:
        return check_interface(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def run_info(args: argparse.Namespace) -> int:
    from ..log.info import log_info

    summary = log_info(args.file)
    if args.json:
        print_json(summary)
        return 0
    state = "yes" if summary["clean"] else f"no — {summary['stopped_because'] or 'no footer'}"
    print_table({
        "file": summary["path"],
        "closed cleanly": state,
        "close reason": summary["close_reason"] or "(none: the writer never finished)",
        "recovered from": summary["recovered_from"] or "-",
        "start": summary["start_time"] or "?",
        "duration_s": summary["duration_s"],
        "steps": summary["steps"],
        "dropped messages": (summary["dropped_messages"] if summary["dropped_known"] else
                             f"{summary['dropped_messages']} or more (not known: no close record)"),
        "faults": summary["faults"],
        "git revision": summary["git_revision"] or "?",
        "host": summary["host"] or "?",
    })
    print("\nenvironment:")
    versions = ", ".join(f"{k} {v or '(absent)'}" for k, v in summary["versions"].items())
    print(f"  versions: {versions or '(not recorded)'}")
    for key, value in summary["environment"].items():
        print(f"  {key}: {value if value != '' else '(none)'}")
    print("  real-time settings: " + ("; ".join(summary["realtime"]) or "(no REALTIME event)"))
    print("\nchannels:")
    width = max((len(c["topic"]) for c in summary["channels"]), default=5)
    for c in summary["channels"]:
        print(f"  {c['topic']:<{width}}  {c['messages']:>9}  {c['schema']} ({c['encoding']})")
    if summary["events"]:
        print("\nevents:")
        for e in summary["events"]:
            print(f"  {e['t_s']:10.3f} s  {e['level']:<7}  {e['name']}: {e['message']}")
    return 0


def run_recover(args: argparse.Namespace) -> int:
    from ..log.reader import recover

    contents = recover(args.file, args.output, overwrite=args.force)
    recovery = contents.metadata["beamrig.recovery"]
    print(f"wrote {args.output}: {recovery['messages']} messages, {contents.duration_s:.3f} s"
          + ("" if recovery["source_clean"] == "True"
             else f" (source stopped: {recovery['stopped_because']})"))
    if contents.close_reason is None:  # the writer never finished: say what the file cannot have
        print(f"lost: everything the run logged after {contents.duration_s:.3f} s (the writer "
              "stopped without closing the log: killed, or a write failed) and the count of "
              f"messages dropped after that ({contents.dropped} reported before); the run's "
              "summary has log_failure and log_dropped")
    else:
        print(f"lost: {contents.dropped} messages dropped during the run "
              f"(the log was closed: {contents.close_reason})")
    return 0


def run_export(args: argparse.Namespace) -> int:
    from ..log.export import SUFFIX, export
    from ..log.reader import read_log

    out = Path(args.output) if args.output else Path(args.file).with_suffix(SUFFIX[args.format])
    count = export(read_log(args.file), args.format, out, channel=args.channel,
                   interface=args.interface, overwrite=args.force)
    unit = {"candump": "frames", "asc": "frames", "mat": "records"}.get(args.format, "rows")
    print(f"wrote {out}: {count} {unit}")
    return 0
