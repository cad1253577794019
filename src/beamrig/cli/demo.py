"""``beamrig demo``: the closed loop against the simulated plant, no hardware, in real time.

Starts ``beamrig plant`` as a second process on a private udp_multicast port (or,
with ``--in-process``, a plant thread on a virtual bus), runs the controller here
on the paper's observer scenario, logs the run to MCAP, writes figures from the
log and prints a summary.
"""

from __future__ import annotations

import argparse
import functools
import random
import sys
import time
from pathlib import Path

from ..rig.session import StopRequest
from .common import add_set_argument, positive, print_json
from .control import print_summary
from .live_view import add_live_view_argument, live_address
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
    parser.add_argument("--rate", type=positive, default=DEMO_RATE_HZ, metavar="HZ",
                        help=f"loop rate (default {DEMO_RATE_HZ:g} Hz, so that the demo rides through "
                             "the stalls of a busy laptop; the rig's nominal rate is rig.rate_hz)")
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
    request = StopRequest()
    with stop_on_signals(request):  # from the very start: no window for an orphaned plant
        return _run(args, request)


def _run(args: argparse.Namespace, request: StopRequest) -> int:
    from .. import config
    from ..log.output import refuse_existing
    from ..log.reader import read_log
    from ..plots import plot_run
    from ..report import write_report
    from ..rig.session import PlantProcess, PlantThread, run_controller
    from .report import report_path
    from ..units import Scaling

    cfg = config.load(args.config, [*args.set, *drive_sets(args)])
    if args.mode == "lockstep":  # the controller waits for the lockstep plant (rig/sync_clock.py)
        cfg = config.replaced(cfg, {"rig.lockstep": True})
    duration = args.duration
    if duration is None:
        duration = Scaling.from_config(cfg).time_to_si(cfg.time.duration)
    log_file = Path(args.log) if args.log else fresh_log_name(Path("runs"), "demo")
    refuse_existing(log_file, args.force)  # before the plant starts, not after
    live = live_address(args)  # a busy port, too
    log_file.parent.mkdir(parents=True, exist_ok=True)
    figures = Path(args.figures) if args.figures else log_file.with_suffix("")
    announce = (lambda text: print(text, file=sys.stderr)) if args.json else print

    run = functools.partial(run_controller, cfg, rate=args.rate, duration=duration, log_file=log_file,
                            announce=announce, overwrite=args.force, stop=request, live=live,
                            watch=watch_with_status)
    if args.in_process:
        bus = f"virtual:demo-{time.strftime('%Y%m%d-%H%M%S')}-{random.randrange(1 << 30)}"
        with PlantThread(cfg, bus, rate_hz=args.rate, mode=args.mode) as plant:
            summary = run(bus).to_json()
    else:
        bus = f"udp_multicast:{random.randrange(20000, 60000)}"
        with PlantProcess(_plant_command(args, bus, duration + 60.0)) as plant:
            if not plant.wait_ready(request):
                announce("demo: stopped before the plant was ready; nothing was run")
                return 0
            announce(f"demo: simulated plant running as process {plant.pid} on {bus}")
            summary = run(bus).to_json()
    plant_summary = plant.summary
    contents = read_log(log_file)
    summary["figures"] = str(figures)
    summary["figure_files"] = [str(p) for p in plot_run(contents, figures)]
    summary["report"] = str(write_report(contents, report_path(log_file), overwrite=args.force))
    summary["plant"] = plant_summary
    if args.json:
        print_json(summary)
    else:
        print_summary(summary)
        if plant_summary:
            print(f"plant: settling time {plant_summary['settling_time_s']} s, norm "
                  f"{plant_summary['initial_l2_norm']:.4g} -> {plant_summary['final_l2_norm']:.4g}, "
                  f"energy at end {plant_summary.get('energy_final', float('nan')):.3g}, drive "
                  f"{plant_summary['drive_state']}")
        print(f"figures: {figures}/")
        print(f"report: {summary['report']}")
    return 0 if summary["fault"] is None else 1
