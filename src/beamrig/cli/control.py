"""``beamrig control --bus BUS``: the live control loop (bench rig or simulated plant)."""

from __future__ import annotations

import argparse
import sys

from ..units import Scaling
from ..errors import BeamrigError
from .common import print_json, warn_under_resolved
from .live_view import add_live_view_argument, add_tuning_argument, live_address
from .live import (StopRequest, add_drive_argument, add_live_arguments, bus_options, drive_sets,
                   log_path, run_in_thread, stop_on_signals, wait_with_status)


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "control", help="run the fixed-rate control loop on a bus",
        description="Each cycle: SYNC, collect tip sensor and encoder, step the observer, "
                    "U = -c0*w^(1) - c1*w^_t(1), saturate, send the force command.")
    add_live_arguments(parser)
    parser.add_argument("--log", metavar="FILE|DIR", help="record the run to MCAP")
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


def run_controller(cfg, bus_spec: str, *, rate, duration, log_file, announce=print, bus_options=None,
                   overwrite: bool = False, stop: StopRequest | None = None, excite=None,
                   live=None, clear_fault: bool = False):
    """Open the bus and the log, run the loop with signal handling; return the summary.

    ``stop``: the command's :class:`~beamrig.cli.live.StopRequest`, installed before
    anything slow ran (a signal that came before the loop stops it in its first cycle).

    An existing ``log_file`` is refused (:class:`~beamrig.errors.OutputExistsError`)
    unless ``overwrite``.  ``live``: a :class:`~beamrig.log.live_view.LiveAddress`
    the log's writer process also serves the run at (needs ``log_file``).
    """
    from ..protocol.bus import open_bus, receive_filters
    from ..protocol.frames import Node
    from ..rig.controller import ControllerNode, open_controller_log
    from ..rig.drive_backend import drive_filters

    filters = receive_filters(Node.CONTROLLER) + drive_filters(cfg)
    with open_bus(bus_spec, filters=filters, **(bus_options or {})) as bus:
        node = ControllerNode(cfg, bus, rate_hz=rate, duration_s=duration, excitation=excite,
                              clear_fault=clear_fault)
        log = None
        stopped_by: list[str] = []  #: who stopped the run from the live view
        if log_file is not None:
            log = node.log = open_controller_log(log_file, node.cfg, bus_spec, overwrite=overwrite, live=live,
                                                 excitation=node.excitation)
        try:
            warn_under_resolved(node.cfg, announce=announce)
            announce(f"control: {node.rate_hz:g} Hz on {bus_spec}, observer {node.compute.observer_label}, "
                     f"{cfg.nodes} nodes" + (f", logging to {log_file}" if log_file else "")
                     + (f", excitation {excite} (law off; hold {node.excitation.gains.hold_n_per_m:.4g} N/m, "
                        f"{node.excitation.gains.hold_ns_per_m:.4g} N s/m)" if excite is not None else ""))
            request = stop if stop is not None else StopRequest()
            with stop_on_signals(request):
                request.attach(node.stop)
                try:
                    thread, box = run_in_thread(node.run, "control-loop")
                    wait_with_status(thread, lambda: _status_line(node),
                                     tick=_operator_tick(log, node, request, announce, stopped_by))
                finally:
                    request.detach(node.stop)
        finally:
            close_error = _close_log(log)
    if "error" in box:
        raise box["error"]
    summary = box["result"]
    summary["events"] = [e.line() for e in node.events]
    if stopped_by:
        summary["stopped_by"] = stopped_by[0]
    summary.update(Scaling.gains_summary(node.cfg))
    if excite is not None:
        summary["excitation"] = str(excite)
    if log is not None:
        summary["log"] = str(log_file)
        summary["log_dropped"] = log.dropped
        summary["log_failure"] = summary.get("log_failure") or log.failure or close_error
    judge_run(summary, node.cfg)
    return summary


def _operator_tick(log, node, request, announce, stopped_by: list[str]):
    """The live view's granted requests: a stop (``/operator/stop``) taken like Ctrl-C,
    ``request()``; a parameter handed to the loop for its next cycle boundary."""
    if log is None:
        return None

    def tick() -> None:
        for note in log.operator_requests():
            kind, _, who = note.partition(" ")
            if kind == "tune":
                name, value, who = who.split(" ", 2)
                node.request_tuning(name, float(value), who)
            elif kind == "stop" and not stopped_by:
                stopped_by.append(who)
                announce(f"control: stop requested from the live view by {who}")
                request()
    return tick


def _close_log(log) -> str | None:
    """Close the run's log; a writer that fails at the end is the run's log failure,
    reported with the summary rather than instead of it."""
    if log is None:
        return None
    try:
        log.close()
    except OSError as exc:
        return str(exc)
    return None


def judge_run(summary: dict, cfg):
    """Set the summary's ``result`` (``ok``/``degraded``) and ``degraded_reasons``."""
    from ..rig.verdict import judge

    verdict = judge(summary, cfg.rig.max_missed_fraction)
    summary["result"], summary["degraded_reasons"] = verdict.result, list(verdict.reasons)
    return verdict


def _status_line(node) -> str:
    st = node.status
    return (f"{st.phase.name.lower():<8} cycle {st.cycle:>7}  {node.rate_hz:g} Hz  "
            f"late p99 {node.stats.recent_percentile('lateness_us', 99):7.1f} us  "
            f"U {st.u_n:+9.4f} N  V^ {st.v_hat:.3e}  lost {st.frames_lost}")


def run(args: argparse.Namespace) -> int:
    from .. import config

    request = StopRequest(interrupt=True)
    with stop_on_signals(request):  # from the start: Ctrl-C before the loop interrupts the start-up
        cfg = config.load(args.config, [*args.set, *(["rig.lockstep=true"] if args.lockstep else []),
                                        *drive_sets(args)])
        from ..rig.excitation import ExcitationSpec
        excite = None if args.excite is None else ExcitationSpec.parse(args.excite)
        log_file = log_path(args.log)
        if log_file is not None:  # refused before the bus, the kernel and the JIT, not after
            from ..log.output import refuse_existing
            refuse_existing(log_file, args.force)
        elif args.live is not None:  # the live view is served by the log's writer process
            raise BeamrigError("--live needs --log FILE|DIR (the log's writer process serves it)")
        live = live_address(args, operator=True, cfg=cfg)
        announce = (lambda text: print(text, file=sys.stderr)) if args.json else print
        summary = run_controller(cfg, args.bus, rate=args.rate, duration=args.duration,
                                 log_file=log_file, announce=announce,
                                 bus_options=bus_options(args), overwrite=args.force, stop=request, live=live,
                                 excite=excite, clear_fault=args.clear_fault)
    if args.json:
        print_json(summary)
    else:
        print_summary(summary)
    return 0 if summary["result"] == "ok" else 1


def print_summary(summary: dict) -> None:
    for line in summary["events"]:
        print(line)
    print(f"cycles {summary['cycles']}, missed {summary['missed_cycles']}, overruns {summary['overruns']}, "
          f"frames ok {summary['frames_ok']} lost {summary['frames_lost']} bad {summary['frames_bad']}")
    print(f"lateness p50/p99/p99.9/max {summary['lateness_p50_us']:.1f}/{summary['lateness_p99_us']:.1f}/"
          f"{summary['lateness_p999_us']:.1f}/{summary['lateness_max_us']:.1f} us; "
          f"sensor-to-command p50/p99 {summary['latency_p50_us']:.1f}/{summary['latency_p99_us']:.1f} us; "
          f"compute p99 {summary['compute_p99_us']:.1f} us")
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
