"""``beamrig plant --bus BUS``: the simulated plant node (beam, tip sensor, encoder, drive)."""

from __future__ import annotations

import argparse
import math
import sys

from ..rig.session import StopRequest, run_in_thread
from .common import print_json, warn_under_resolved
from .live import (add_drive_argument, add_live_arguments, bus_options, drive_sets, refuse_default_limits,
                   rig_config_path, stop_on_signals)


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "plant", help="run the simulated plant node on a bus",
        description="Simulated plant: runs the beam model and acts as tip sensor, encoder and "
                    "drive per firmware-protocol/PROTOCOL.md.")
    add_live_arguments(parser)
    add_drive_argument(parser)
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                        help="lockstep: one period per SYNC (deterministic); realtime: own clock")
    parser.add_argument("--watchdog", choices=("cycles", "wall"), default=None,
                        help="the drive's clock: cycles (lockstep default: SYNC periods, host "
                             "stalls up to 2 s ridden through) or wall (realtime default)")
    parser.add_argument("--scheme", choices=("energy", "paper"), default="energy",
                        help="plant discretisation (default energy)")
    parser.add_argument("--faults", default="", metavar="SPEC",
                        help="fault injection on sent frames, e.g. drop=0.01,corrupt=0.001,"
                             "duplicate=0.01,delay=0.01,delay_s=0.002,silent_after_s=3,seed=1")
    parser.add_argument("--noise", default="0,0,0", metavar="W0,PHI0,W",
                        help="sensor noise σ in SI: tip m, tip rad, base m (default 0,0,0)")
    parser.add_argument("--tip-rate", action="store_true", help="also send TIP_RATE (measured w_t(0))")
    parser.add_argument("--json", action="store_true", help="print a JSON summary at the end")
    parser.set_defaults(func=run)


def _noise(text: str) -> tuple[float, float, float]:
    from .. import config
    from ..errors import ConfigError

    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(0 <= v < math.inf for v in values):  # NaN fails too
        raise ConfigError(f"--noise {config.quote(text)}: expected three finite non-negative "
                          "numbers W0,PHI0,W")
    return values


def run(args: argparse.Namespace) -> int:
    request = StopRequest()
    with stop_on_signals(request):  # from the start: a SIGTERM while loading still stops cleanly
        node = _run(args, request)
    summary = node.summary()
    if args.json:
        print_json(summary)
    else:
        from ..model.beam import describe_settling

        print(f"plant: {summary['cycles']} cycles, drive {summary['drive_state']} ({summary['drive_fault']}), "
              f"commands ok {summary['commands_ok']} bad {summary['commands_bad']}, "
              + describe_settling("plant ‖w‖", summary["settling_time_s"], summary["duration_s"]))
        for event in node.events:
            print(f"  {event}")
    return 0


def _run(args: argparse.Namespace, request: StopRequest):
    from .. import config
    from ..protocol.bus import open_bus, receive_filters
    from ..protocol.frames import Node
    from ..rig.faults import FaultPlan
    from ..drives import drive_kind, load
    from ..rig.plant_node import PlantNode

    plan = FaultPlan.parse(args.faults)
    noise = _noise(args.noise)
    cfg = config.load(rig_config_path(args), [*args.set, *drive_sets(args)])
    refuse_default_limits(cfg, args)
    filters = receive_filters(Node.DRIVE) + receive_filters(Node.TIP_SENSOR)
    kind = drive_kind(cfg.rig.drive)  # the simulated drive of rig.drive (beamrig/drives.py)
    if kind.plant_filters is not None:
        filters = filters + load(kind.plant_filters)(cfg)
    with open_bus(args.bus, filters=filters, **bus_options(args)) as bus:
        node = PlantNode(cfg, bus, rate_hz=args.rate, mode=args.mode, faults=plan, noise=noise,
                         scheme=args.scheme, send_tip_rate=args.tip_rate, watchdog=args.watchdog)
        warn_under_resolved(node.cfg, base="controlled", scheme=args.scheme)
        for line in config.si_default_warnings(cfg):  # the stage's own travel limit took it too
            print(f"warning: {line}", file=sys.stderr)
        node.check_realtime()  # rig.require_realtime: refused settings end it before "ready"
        request.attach(node.stop)
        thread, box = run_in_thread(lambda: node.run(args.duration), "plant")
        # "ready" once it serves: its real-time entry (a full collection, mlockall) is behind it
        while not node.serving.wait(0.02) and thread.is_alive():
            pass
        if node.serving.is_set():
            print(f"plant: ready on {args.bus} ({args.mode}, {args.scheme} scheme, {cfg.rig.drive} drive, "
                  f"{node.cfg.rig.rate_hz:g} Hz)", file=sys.stderr, flush=True)
        while thread.is_alive():
            thread.join(0.2)
        if "error" in box:
            raise box["error"]
    return node
