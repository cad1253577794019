"""``beamrig control --bus BUS``: the live control loop (bench rig or simulated plant)."""

from __future__ import annotations

import argparse
import sys

from ..errors import BeamrigError
from ..rig.session import StopRequest
from .common import print_json
from .live_view import add_live_view_argument, add_tuning_argument, live_address
from .live import (add_drive_argument, add_live_arguments, bus_options, default_log, drive_sets, log_path,
                   refuse_default_limits, rig_config_path, stop_on_signals, watch_with_status)


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "control", help="run the fixed-rate control loop on a bus",
        description="Each cycle: SYNC, collect tip sensor and encoder, step the observer, "
                    "U = -c0*w^(1) - c1*w^_t(1), saturate, send the force command.")
    add_live_arguments(parser)
    parser.add_argument("--log", metavar="FILE|DIR",
                        help="record the run to MCAP (on a hardware bus the default is runs/; "
                             "on virtual:, udp_multicast and vcan* no log unless given)")
    parser.add_argument("--no-log", action="store_true",
                        help="a hardware-bus run without its log (a person's decision)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing log")
    parser.add_argument("--json", action="store_true", help="print the run summary as JSON")
    add_live_view_argument(parser)
    add_tuning_argument(parser)
    parser.add_argument("--excite", metavar="SPEC", default=None,
                        help="identification run, the law off: 'hold' (tap test: the base held) or "
                             "'chirp:F0:F1:T:AMP' (Hz, Hz, s, N: a base-force chirp, then the hold)")
    parser.add_argument("--lockstep", action="store_true",
                        help="against a lockstep plant: wait for each cycle's replies, riding "
                             "through host stalls (= --set rig.lockstep=true)")
    add_drive_argument(parser)
    parser.add_argument("--clear-fault", action="store_true",
                        help="reset a drive fault at start (a person's decision: only after its cause "
                             "is understood and gone)")
    parser.set_defaults(func=run)


def judge_run(summary: dict, cfg):
    """Set the summary's ``result`` (``ok``/``degraded``) and ``degraded_reasons``."""
    from ..rig.verdict import judge_into

    return judge_into(summary, cfg.rig.max_missed_fraction)


def run(args: argparse.Namespace) -> int:
    from .. import config

    request = StopRequest(interrupt=True)
    with stop_on_signals(request):  # from the start: Ctrl-C before the loop interrupts the start-up
        if args.log is not None and args.no_log:
            raise BeamrigError("--log and --no-log: give one")
        cfg = config.load(rig_config_path(args), [*args.set, *(["rig.lockstep=true"] if args.lockstep else []),
                                        *drive_sets(args)])
        refuse_default_limits(cfg, args)
        from ..rig.excitation import ExcitationSpec
        excite = None if args.excite is None else ExcitationSpec.parse(args.excite)
        log_file = log_path(default_log(args))
        if log_file is not None:  # refused before the bus, the kernel and the JIT, not after
            from ..log.output import check_writable, refuse_busy, refuse_existing
            refuse_existing(log_file, args.force)
            refuse_busy(log_file)  # --force replaces a finished log, never one another run writes
            check_writable(log_file.parent, "log")
        elif args.live is not None:  # the live view is served by the log's writer process
            raise BeamrigError("--live needs --log FILE|DIR (the log's writer process serves it)")
        live = live_address(args, operator=True, cfg=cfg)
        announce = (lambda text: print(text, file=sys.stderr)) if args.json else print
        from ..rig.session import run_controller
        summary = run_controller(cfg, args.bus, rate=args.rate, duration=args.duration,
                                 log_file=log_file, announce=announce, watch=watch_with_status,
                                 bus_options=bus_options(args), overwrite=args.force, stop=request, live=live,
                                 excite=excite, clear_fault=args.clear_fault).to_json()
        judge_run(summary, cfg)
    if args.json:
        print_json(summary)
    else:
        print_summary(summary)
    return 0 if summary["result"] == "ok" else 1


def print_summary(summary: dict) -> None:
    for line in summary["events"]:
        print(line)
    print(f"cycles {summary['cycles']}, missed {summary['missed_cycles']}, overruns {summary['overruns']}, "
          f"frames ok {summary['frames_ok']} lost {summary['frames_lost']} bad {summary['frames_bad']}; "
          f"E2E counters lost {summary['e2e_lost']} repeated {summary['e2e_repeated']}"
          + (f"; frames of another master {summary['foreign_master_frames']}"
             if summary.get("foreign_master_frames") else ""))
    print(f"lateness p50/p99/p99.9/max {summary['lateness_p50_us']:.1f}/{summary['lateness_p99_us']:.1f}/"
          f"{summary['lateness_p999_us']:.1f}/{summary['lateness_max_us']:.1f} us; "
          f"sensor-to-command p50/p99 {summary['latency_p50_us']:.1f}/{summary['latency_p99_us']:.1f} us; "
          f"compute p99 {summary['compute_p99_us']:.1f} us")
    if summary.get("law") == "lqr":
        print("law: lqr (the c0, c1 below are the config's passivity gains, not used)")
    if "c0" in summary:
        print(f"gains c0 {summary['c0']:.4g}, c1 {summary['c1']:.4g} (model units) = "
              f"{summary['stiffness_N_per_m']:.4g} N/m, {summary['damping_Ns_per_m']:.4g} N s/m")
    if "observer_kind" in summary:
        print(f"observer: {summary['observer_kind']}")
    if summary.get("log"):
        print(f"log: {summary['log']} (dropped {summary['log_dropped']})"
              + (f"; FAILED: {summary['log_failure']} (the file keeps what came before: "
                 "beamrig log recover)" if summary.get("log_failure") else ""))
    reasons = summary.get("degraded_reasons") or []
    print("result: " + ("degraded: " + "; ".join(reasons) if reasons else "ok"))
