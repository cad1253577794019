"""``beamrig replay FILE``: re-run the observer and the law on a run log's measurements."""

from __future__ import annotations

import argparse
import sys
import time

from .common import add_config_arguments, positive, print_json, print_table
from .live_view import add_live_view_argument, live_address


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "replay", help="re-run observer and controller on a log's logged measurements",
        description="Feed every logged cycle's measurements to the controller computation again. "
                    "With the logged config the commands are reproduced exactly; with --config "
                    "or --set it is an open-loop what-if study (the plant's response to the new "
                    "commands is unknown: the observer still sees the logged measurements).")
    parser.add_argument("file", metavar="FILE", help="a beamrig MCAP log (complete or truncated)")
    parser.add_argument("--config", metavar="OVERRIDE",
                        help="YAML file with the config keys to change (merged over the logged config)")
    add_config_arguments(parser, required=False)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--plot", metavar="DIR", help="write the comparison figure into DIR")
    add_live_view_argument(parser)
    parser.add_argument("--speed", type=positive, default=1.0, metavar="X",
                        help="with --live: stream the log at X times real time (default 1), "
                             "from the first client's subscription")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Exit 0, or 1 when the log disagrees with itself or (exact replay) with its replay."""
    from ..replay import plot_replay, replay

    live = live_address(args)  # a busy port is refused before the work
    result = replay(args.file, override=args.config, sets=args.set)
    if live is not None:
        _stream(args.file, live, args.speed)
    summary = result.summary()
    if args.plot:
        summary["figures"] = [str(p) for p in plot_replay(result, args.plot)]
    if args.json:
        print_json(summary)
        return _verdict(result)
    print_table({
        "file": summary["file"],
        "closed cleanly": "yes" if result.clean else f"no — {result.stopped_because or 'no footer'}",
        "steps": summary["steps"],
        "missing cycles": summary["missing_cycles"],
        "rate_hz": f"{result.rate_hz:g} (from the {result.rate_source})",
        "max |ΔU| [N]": summary["max_abs_command_diff"],
        "replay speed": f"{summary['replay_speed_x']:.0f}x real time",
    })
    if result.what_if:
        print("\nwhat-if (open loop: the observer sees the logged measurements):")
        for key, change in summary["changed"].items():
            print(f"  {key}: {change['logged']} -> {change['replayed']}")
    rows = (("max |U| [N]", "max_abs_u_n"), ("RMS U [N]", "rms_u_n"),
            ("settling of ‖ŵ‖ [s]", "settling_time_s"), ("final V̂", "final_v_hat"))
    print(f"\n{'':<22}{'logged':>14}{'replayed':>14}")
    for label, key in rows:
        print(f"{label:<22}{_cell(summary['logged'][key])}{_cell(summary['replayed'][key])}")
    if args.plot:
        print(f"\nfigure written to {summary['figures'][0]}")
    return _verdict(result)


def _stream(path: str, address, speed: float) -> None:
    """Serve the log's channels at ``address`` and stream its messages once a client subscribes."""
    from ..log.live_view import LiveServer, stream_log

    with LiveServer(address) as server:
        print(f"live view: waiting for a client to subscribe on {address.url} (Ctrl-C: stop)",
              file=sys.stderr)
        while not server.subscribed.wait(0.5):  # a timeout keeps Ctrl-C responsive
            pass
        time.sleep(0.25)  # one subscribe op names several channels; the SDK takes them one by one
        count = stream_log(path, server, speed)
        print(f"live view: streamed {count} messages at {speed:g}x", file=sys.stderr)
        time.sleep(1.0)  # let the clients' queues drain before the server closes


def _verdict(result) -> int:
    """A mismatch fails the replay: one ``error:`` line naming the first one, exit 1."""
    if result.consistent:
        return 0
    kind = "the log is inconsistent" if result.what_if else "the exact replay differs from the log"
    first = result.mismatches[0]
    more = f" (and {len(result.mismatches) - 1} more)" if len(result.mismatches) > 1 else ""
    print(f"error: {result.path}: {kind}: {first.message}{more}", file=sys.stderr)
    return 1


def _cell(value: float | None) -> str:
    return f"{'-':>14}" if value is None else f"{value:>14.6g}"
