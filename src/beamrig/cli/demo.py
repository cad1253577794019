"""``beamrig demo``: the closed loop against the simulated plant, no hardware, in real time.

Starts ``beamrig plant`` as a second process on a private udp_multicast port (or,
with ``--in-process``, a plant thread on a virtual bus), runs the controller here
on the paper's observer scenario, logs the run to MCAP, writes figures from the
log and prints a summary.
"""

from __future__ import annotations

import argparse
import json
import random
import subprocess
import sys
import threading
import time
from pathlib import Path

from .common import add_set_argument, positive, print_json
from .control import print_summary, run_controller
from .live_view import add_live_view_argument, live_address
from .live import (DEFAULT_RIG_CONFIG, StopRequest, add_drive_argument, drive_sets, fresh_log_name,
                   stop_on_signals)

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


def _start_plant(cmd: list[str]) -> subprocess.Popen:
    """The plant process, in a session of its own (a terminal's Ctrl-C reaches only the
    demo, which disables the drive before it stops the plant) and tied to this process's
    life (it dies with the demo, even a SIGKILLed one: :mod:`beamrig.rig.lifeline`)."""
    from ..rig.lifeline import child_environment, die_with_parent

    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=die_with_parent,
                            env=child_environment())


def _wait_ready(proc: subprocess.Popen, stop, timeout_s: float = 120.0) -> bool:
    """Wait for the plant's ready line; False if a stop was requested meanwhile."""
    from ..errors import BeamrigError

    lines: list[str] = []
    ready = threading.Event()

    def reader():
        for line in proc.stderr:
            lines.append(line.rstrip())
            if line.startswith("plant: ready"):
                ready.set()

    threading.Thread(target=reader, daemon=True).start()
    t_end = time.monotonic() + timeout_s
    while not ready.wait(0.1):
        if stop.requested:
            return False
        if proc.poll() is not None or time.monotonic() > t_end:
            proc.kill()
            raise BeamrigError("simulated plant did not start: " + (" | ".join(lines[-5:]) or "no output"))
    return True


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

    plant_summary = None
    if args.in_process:
        from ..protocol.bus import open_bus
        from ..rig.plant_node import PlantNode

        bus = f"virtual:demo-{time.strftime('%Y%m%d-%H%M%S')}-{random.randrange(1 << 30)}"
        # the default filters pass beamrig's IDs only; the CiA 402 drive needs its CANopen ones too
        with open_bus(bus, **({"filters": None} if cfg.rig.drive == "cia402" else {})) as plant_bus:
            if cfg.rig.drive == "cia402":  # the simulated CiA 402 drive
                from ..cia402.plant import Cia402PlantNode as PlantNode
            plant = PlantNode(cfg, plant_bus, rate_hz=args.rate, mode=args.mode)
            thread = threading.Thread(target=plant.run, name="plant", daemon=True)
            thread.start()
            try:
                summary = run_controller(cfg, bus, rate=args.rate, duration=duration,
                                         log_file=log_file, announce=announce,
                                         overwrite=args.force, stop=request, live=live)
            finally:
                plant.stop()
                thread.join(2.0)
            plant_summary = plant.summary()
    else:
        bus = f"udp_multicast:{random.randrange(20000, 60000)}"
        proc = _start_plant(_plant_command(args, bus, duration + 60.0))
        try:
            if not _wait_ready(proc, request):
                announce("demo: stopped before the plant was ready; nothing was run")
                return 0
            announce(f"demo: simulated plant running as process {proc.pid} on {bus}")
            summary = run_controller(cfg, bus, rate=args.rate, duration=duration,
                                     log_file=log_file, announce=announce,
                                     overwrite=args.force, stop=request, live=live)
        finally:
            proc.terminate()  # the plant stops on SIGTERM and prints its summary
            try:
                out, _ = proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                out, _ = proc.communicate()
        try:
            plant_summary = json.loads(out) if out.strip() else None
        except json.JSONDecodeError:
            plant_summary = None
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
