"""``beamrig simulate CONFIG``: the offline closed-loop simulation."""

from __future__ import annotations

import argparse

from .common import add_config_arguments, load_config, print_json, print_table, warn_under_resolved


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "simulate", help="run the offline simulation (paper scheme or energy scheme)",
        description="Simulate the shear beam on its moving base under the configured law.")
    add_config_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--plot", metavar="DIR", help="write PNG figures into DIR")
    parser.add_argument("--log", metavar="FILE",
                        help="write the run as an MCAP run log (the live log's format)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing log")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..offline import simulate_configured  # numba import deferred to here
    from ..study.points import simulation_summary

    cfg = load_config(args)
    if args.log:  # refuse an existing log before the run, not after it
        from ..log.output import refuse_existing
        refuse_existing(args.log, args.force)
    warn_under_resolved(cfg)
    result = simulate_configured(cfg)
    summary = simulation_summary(cfg, result)  # the one summary, shared with beamrig sweep
    if args.log:
        from ..offline.log import write_simulation_log
        # one /step per computed command (docs/log-format.md: the paper scheme has one fewer)
        summary["log_steps"] = write_simulation_log(result, args.log, overwrite=args.force)
        summary["log"] = args.log
    if args.plot:
        from ..offline import plot_configured
        summary["figures"] = [str(p) for p in plot_configured(result, args.plot)]
    from ..rig.verdict import judge_into
    verdict = judge_into(summary, cfg.rig.max_missed_fraction)  # offline: the energy rule decides
    if args.json:
        print_json(summary)
    else:
        print_table({k: v for k, v in summary.items() if k not in ("figures", "result", "degraded_reasons")})
        if args.plot:
            print(f"figures written to {args.plot}/")
        print(verdict.line())
    return verdict.exit_status
