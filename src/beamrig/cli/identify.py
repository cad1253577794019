"""``beamrig identify LOG``: modal frequencies, damping and the beam model from a tap test or a chirp."""

from __future__ import annotations

import argparse

from .common import print_json


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "identify", help="identify the beam (modes, eps, time unit, carriage mass) from a log",
        description="From a 'control --excite hold|chirp:…' log (or any log with a free decay): "
                    "modes by ERA from the tip signals, then eps and the time unit from the "
                    "clamped-base frequencies, the carriage mass from the chirp.")
    parser.add_argument("log", metavar="LOG", help="a beamrig MCAP log")
    parser.add_argument("--modes", type=int, default=4, metavar="K",
                        help="modes to identify (default 4)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--write-config", metavar="OUT",
                        help="write the identified model: block as YAML to OUT")
    parser.add_argument("--force", action="store_true", help="overwrite an existing OUT")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..identify import identify

    if args.write_config:  # refused before the work, not after it
        from ..log.output import refuse_existing
        refuse_existing(args.write_config, args.force)
    result = identify(args.log, modes=args.modes)
    summary = result.summary()
    if args.write_config:
        from ..log.output import atomic_output
        with atomic_output(args.write_config, inputs=[args.log], overwrite=args.force) as tmp:
            tmp.write_text(result.config_block())
        summary["config_written"] = args.write_config
    if args.json:
        print_json(summary)
        return 0
    print(f"identify {args.log} ({summary['excitation'] or 'free decay'}): "
          f"{len(summary['modes'])} modes by ERA")
    print(f"{'mode':>4}  {'Hz':>10}  {'± Hz':>8}  {'zeta':>8}  {'± zeta':>8}  {'model Hz':>10}")
    for k, m in enumerate(summary["modes"], 1):
        print(f"{k:>4}  {m['hz']:>10.5g}  {m['hz_std']:>8.2g}  {m['zeta']:>8.4g}  "
              f"{m['zeta_std']:>8.2g}  {m['model_hz']:>10.5g}")
    print(f"eps {summary['eps']:.6g} (± {summary['eps_std']:.2g}, logged {summary['logged_eps']:.6g}), "
          f"time unit {summary['time_unit_s']:.6g} s (± {summary['time_unit_std_s']:.2g}), "
          f"frequency residual {summary['residual']:.2g}")
    if summary["base_mass"] is not None:
        print(f"base mass {summary['base_mass']:.6g} (± {summary['base_mass_std']:.2g}) model units "
              f"(logged {summary['logged_base_mass']:.6g}), "
              f"|W/U| residual {summary['frf_residual']:.2g} (log magnitude, median)")
    if "physical" in summary:
        p = summary["physical"]
        print(f"physical (L, rho_A as logged): EI {p['EI']:.6g} N m^2, kappa_G_A {p['kappa_G_A']:.6g} N, "
              f"base mass {p['base_mass']:.6g} kg")
    if args.write_config:
        print(f"config block written to {args.write_config}")
    return 0
