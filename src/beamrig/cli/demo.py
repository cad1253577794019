"""``beamrig demo``: the closed loop against the simulated plant, no hardware, in real time.

Starts ``beamrig plant`` as a second process on a private udp_multicast port (or,
with ``--in-process``, a plant thread on a virtual bus), runs the controller here
on the paper's observer scenario, logs the run to MCAP, writes figures from the
log and prints a summary.
"""

from __future__ import annotations

import argparse
import random
import sys
from pathlib import Path

from ..rig.session import StopRequest
from .common import add_set_argument, positive, print_json
from .control import judge_run, print_summary
from .live_view import add_live_view_argument, add_tuning_argument, live_address
from .live import (DEFAULT_RIG_CONFIG, add_drive_argument, drive_sets, fresh_log_name, stop_on_signals,
                   watch_with_status)

DEMO_RATE_HZ = 100.0  # the paper's own step Δt = 0.01, in real time


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "demo", help="closed loop against the simulated plant (the README's main job)",
        description="Run the paper's observer-based scenario in real time against the simulated "
                    "plant, log it to MCAP and plot it.")
    parser.add_argument("--config", default=DEFAULT_RIG_CONFIG,
                        help=f"config (default {DEFAULT_RIG_CONFIG})")
    add_set_argument(parser)
    parser.add_argument("--duration", type=positive, default=None, metavar="S",
                        help="seconds of control (default: time.duration of the config, in s)")
    parser.add_argument("--rate", type=positive, default=None, metavar="HZ",
                        help="loop rate (default: the config's rig.rate_hz; a config that sets none "
                             f"runs at {DEMO_RATE_HZ:g} Hz, the paper's step in real time, which rides "
                             "through the stalls of a busy laptop)")
    parser.add_argument("--log", metavar="FILE", help="MCAP file (default runs/demo-<time>.mcap)")
    parser.add_argument("--figures", metavar="DIR", help="figure folder (default next to the log)")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                        help="plant mode (default lockstep)")
    parser.add_argument("--in-process", action="store_true",
                        help="run the plant as a thread on a virtual bus instead of a process")
    add_drive_argument(parser)
    parser.add_argument("--force", action="store_true", help="overwrite an existing log")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_live_view_argument(parser)
    add_tuning_argument(parser)
    parser.set_defaults(func=run)


def _plant_command(args, bus: str, duration: float) -> list[str]:
    cmd = [sys.executable, "-m", "beamrig", "plant", "--bus", bus, "--config", args.config,
           "--mode", args.mode, "--json", "--duration", f"{duration:.3f}"]
    for item in args.set:
        cmd += ["--set", item]
    cmd += ["--rate", str(args.rate)]
    if args.drive is not None:
        cmd += ["--drive", args.drive]
    return cmd


def run(args: argparse.Namespace) -> int:
    # from the very start: no window for an orphaned plant; Ctrl-C before and after the
    # loop interrupts (start-up, figures), during it stops the loop safely
    request = StopRequest(interrupt=True)
    with stop_on_signals(request):
        return _run(args, request)


def demo_rate(args, cfg_path: str, sets: list[str]) -> tuple[float, str]:
    """The loop rate and why: ``--rate``, else the config's ``rig.rate_hz``, else the
    paper's step in real time (a config that leaves the rig's rate at its default)."""
    from .. import config

    if args.rate is not None:
        return args.rate, "--rate"
    tree = config.apply_overrides(config.read_raw(cfg_path), sets)
    rig = tree.get("rig") or {}
    if isinstance(rig, dict) and rig.get("rate_hz") is not None:
        return float(rig["rate_hz"]), "the config's rig.rate_hz"
    return DEMO_RATE_HZ, "the paper's step 0.01 in real time: the config sets no rig.rate_hz"


def run_in_process(cfg, rate: float, duration: float, log_file, *, mode: str = "lockstep",
                   announce=print, overwrite: bool = False, stop: StopRequest | None = None,
                   live=None) -> tuple[dict, dict]:
    """``demo --in-process``: :func:`beamrig.rig.session.run_demo_in_process` with the
    console's status line."""
    from ..rig.session import run_demo_in_process

    return run_demo_in_process(cfg, rate, duration, log_file, mode=mode, announce=announce,
                               overwrite=overwrite, stop=stop, live=live, watch=watch_with_status)


def _run(args: argparse.Namespace, request: StopRequest) -> int:
    from .. import config
    from ..log.output import check_writable, refuse_busy, refuse_existing
    from .report import report_path

    sets = [*args.set, *drive_sets(args)]
    cfg = config.load(args.config, sets)
    args.rate, why = demo_rate(args, args.config, sets)
    # the plant process runs the energy scheme: the log's config says what ran
    cfg = config.replaced(cfg, {"sim.scheme": "energy"})
    if args.mode == "lockstep":  # the controller waits for the lockstep plant (rig/sync_clock.py)
        cfg = config.replaced(cfg, {"rig.lockstep": True})
    duration = args.duration
    if duration is None:
        duration = cfg.scaling.time_to_si(cfg.time.duration)
    log_file = Path(args.log) if args.log else fresh_log_name(Path("runs"), "demo")
    refuse_existing(log_file, args.force)  # before the plant starts, not after
    refuse_busy(log_file)  # --force replaces a finished log, never one another run writes
    live = live_address(args, operator=True, cfg=cfg)  # a busy port, too
    figures = Path(args.figures) if args.figures else log_file.with_suffix("")
    for directory, what in ((log_file.parent, "log"), (figures, "figures"),
                            (report_path(log_file).parent, "report")):
        check_writable(directory, what)
    log_file.parent.mkdir(parents=True, exist_ok=True)
    announce = (lambda text: print(text, file=sys.stderr)) if args.json else print
    announce(f"demo: {args.rate:g} Hz ({why}), {duration:g} s, {args.mode} plant")

    plant_summary = None
    if args.in_process:
        summary, plant_summary = run_in_process(cfg, args.rate, duration, log_file, mode=args.mode,
                                                announce=announce, overwrite=args.force,
                                                stop=request, live=live)
    else:
        from ..rig.session import PlantProcess, run_controller

        bus = f"udp_multicast:{random.randrange(20000, 60000)}"
        with PlantProcess(_plant_command(args, bus, duration + 60.0)) as plant:
            if not plant.wait_ready(request):
                announce("demo: stopped before the plant was ready; nothing was run")
                return 0
            announce(f"demo: simulated plant running as process {plant.pid} on {bus}")
            summary = run_controller(cfg, bus, rate=args.rate, duration=duration,
                                     log_file=log_file, announce=announce,
                                     overwrite=args.force, stop=request, live=live,
                                     watch=watch_with_status).to_json()
        plant_summary = plant.summary
    summary["plant"] = plant_summary
    verdict = judge_run(summary, cfg)
    request.detach_all()  # the loop is over: Ctrl-C interrupts the figures
    _outputs(summary, log_file, figures, args.force, request)
    if args.json:
        print_json(summary)
    else:
        print_summary(summary)
        if plant_summary:
            print(plant_line(plant_summary))
        print(f"figures: {summary['figures']}" + ("/" if summary["figure_files"] else ""))
        print(f"report: {summary['report']}")
    return verdict.exit_status


def plant_line(plant: dict) -> str:
    """The plant's truth in one line: settling of its ‖w‖ (named as such), norm, energy, drive."""
    from ..model.beam import describe_settling

    energy = plant.get("energy_final")
    return (f"{describe_settling('plant ‖w‖', plant['settling_time_s'], plant.get('duration_s'))}, norm "
            f"{plant['initial_l2_norm']:.4g} -> {plant['final_l2_norm']:.4g}"
            + ("" if energy is None else
               f", energy {plant.get('energy_initial', float('nan')):.3g} -> {energy:.3g}")
            + f", drive {plant['drive_state']}"
            + (f" (was {plant['drive_state_at_stop']} when the plant stopped)"
               if plant.get("drive_state_at_stop") not in (None, plant["drive_state"]) else "")
            + (f", {plant['steps_skipped']} model steps skipped (longest stall "
               f"{plant['longest_stall_s']:.3f} s)" if plant.get("steps_skipped") else ""))


def _outputs(summary: dict, log_file: Path, figures: Path, overwrite: bool, request) -> None:
    """Figures and the report from the log; none from a run stopped in its start-up or
    whose log failed (they would show a fragment as if it were the run)."""
    from ..log.reader import read_log
    from ..plots import plot_run
    from ..report import write_report
    from .report import report_path

    summary["figure_files"], summary["report"] = [], None
    if summary.get("log_failure"):
        summary["figures"] = "not written: the log failed"
        summary["report"] = "not written: the log failed"
        return
    if request.requested and not summary.get("running_cycles"):
        summary["figures"] = summary["report"] = "not written: stopped before the drive was enabled"
        return
    summary["figures"] = str(figures)
    try:
        contents = read_log(log_file)
        summary["figure_files"] = [str(p) for p in plot_run(contents, figures)]
        summary["report"] = str(write_report(contents, report_path(log_file), overwrite=overwrite))
    except KeyboardInterrupt:
        summary["figures"] = f"{figures} (interrupted: incomplete)"
        summary["report"] = summary["report"] or "not written: interrupted"
