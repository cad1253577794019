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
    parser.add_argument("--tip-mass-kg", type=float, default=None, metavar="M",
                        help="the mass at the tip (sensor and mount, from a scale) in kg: a point "
                             "mass at x = 0 in the identification model, and plant.tip_mass_kg in "
                             "the written config")
    parser.add_argument("--start", type=float, default=None, metavar="S",
                        help="the free decay starts here (s from the first RUNNING cycle; default: "
                             "at the release, found from the tip signal)")
    parser.add_argument("--end", type=float, default=None, metavar="S",
                        help="the free decay ends here (s; default: the end, or before a second tap)")
    parser.add_argument("--base-config", metavar="CONFIG", default=None,
                        help="a config whose model.physical gives kappa_G_A and base_mass where "
                             "the log does not determine them (the material's, the carriage's)")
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
    result = identify(args.log, modes=args.modes, tip_mass_kg=args.tip_mass_kg,
                      start_s=args.start, end_s=args.end, base_config=args.base_config)
    summary = result.summary()
    if args.write_config:
        from ..log.output import atomic_output
        with atomic_output(args.write_config, inputs=[args.log], overwrite=args.force) as tmp:
            tmp.write_text(result.config_block())
        summary["config_written"] = args.write_config
    if args.json:
        print_json(summary)
        return 0
    _print(args, summary, result)
    return 0


def _number(value, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def _print(args, summary, result) -> None:
    seg = summary["segment"]
    print(f"identify {args.log} ({summary['excitation'] or 'free decay'}): "
          f"{len(summary['modes'])} modes by ERA, free decay {seg['start']:.3f}–{seg['end']:.3f} s "
          f"({seg['why']})")
    for text in seg["avoided"]:
        print(f"  left out: {text}")
    print(f"{'mode':>4}  {'Hz':>10}  {'± Hz':>8}  {'zeta':>8}  {'± zeta':>8}  {'model Hz':>10}")
    rows = {m["model"]: m for m in summary["modes"]}
    for n in sorted([*rows, *summary["gaps"]]):
        m = rows.get(n)
        if m is None:
            print(f"{n:>4}  {'not found (a gap; not fitted)':>40}")
            continue
        print(f"{n:>4}  {m['hz']:>10.5g}  {m['hz_std']:>8.2g}  {m['zeta']:>8.4g}  "
              f"{m['zeta_std']:>8.2g}  {m['model_hz']:>10.5g}")
    params = summary["parameters"]
    undetermined = "" if params["eps"]["determined"] else " NOT DETERMINED"
    print(f"eps {summary['eps']:.6g} (± {summary['eps_std']:.2g}{undetermined}, logged "
          f"{summary['logged_eps']:.6g}), time unit {summary['time_unit_s']:.6g} s "
          f"(± {summary['time_unit_std_s']:.2g}), frequency residual {summary['residual']:.2g}")
    if summary["base_mass"] is not None:
        print(f"base mass {summary['base_mass']:.6g} (± {summary['base_mass_std']:.2g}) model units "
              f"(logged {summary['logged_base_mass']:.6g}), "
              f"|W/U| residual {summary['frf_residual']:.2g} (log magnitude, median)")
    shown_below = {"base_mass", "base_mass_kg", "kappa_G_A"} if "physical" in summary else set()
    for name, p in params.items():
        if not p["determined"] and name not in shown_below:
            print(f"  {name}: not determined ({p['why']})")
    if "physical" in summary:
        p = summary["physical"]
        sources = result.sources()
        tip = "" if not summary["tip_mass_kg"] else f", tip mass {summary['tip_mass_kg']:g} kg"
        print(f"physical (L, rho_A as logged{tip}): EI {p['EI']:.6g} N m^2, "
              f"kappa_G_A {_number(p['kappa_G_A'], '.6g')} N, base mass {_number(p['base_mass'], '.6g')} kg")
        for key, text in sources.items():
            if text != "identified":
                print(f"  {key}: {text}")
    for text in summary["warnings"]:
        print(f"warning: {text}")
    if args.write_config:
        print(f"config block written to {args.write_config}")
