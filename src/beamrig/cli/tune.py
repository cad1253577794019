"""``beamrig tune CONFIG``: passivity gains that make the slowest of the first K modes decay fastest."""

from __future__ import annotations

import argparse

from .common import add_config_arguments, load_config, print_json


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "tune", help="choose c0, c1: fastest decay of the slowest of the first K modes",
        description="Maximise the smallest decay rate of the first K closed-loop beam modes "
                    "(and the base's mode) over (c0, c1), keeping max |U| within "
                    "control.force_limit for the config's initial condition.")
    add_config_arguments(parser)
    parser.add_argument("--modes", type=int, default=2, metavar="K",
                        help="beam modes in the objective (default 2)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..model.modes import closed_loop_eigenvalues, describe, mode_list
    from ..model.tuning import tune, tuned_modes
    from ..units import Scaling

    cfg = load_config(args)
    result = tune(cfg, args.modes)
    scale = Scaling.from_config(cfg)

    def rows(c0: float, c1: float) -> list[dict]:
        lam = closed_loop_eigenvalues(cfg.model.eps, cfg.model.base_mass, cfg.nodes, c0, c1)
        return describe(tuned_modes(mode_list(lam), args.modes), scale.time_s)

    out = {**Scaling.gains_summary(cfg, result.c0, result.c1),
           "before": rows(cfg.control.c0, cfg.control.c1), "after": rows(result.c0, result.c1),
           "modes": result.modes, "objective": "slowest decay rate",
           "slowest_decay_rate_per_s_before": result.decay_rate_before / scale.time_s,
           "slowest_decay_rate_per_s": result.decay_rate / scale.time_s,
           "max_abs_force": result.force.max_abs_force,
           "max_abs_force_N": scale.force_to_si(result.force.max_abs_force),
           "force_bound_N": scale.force_to_si(result.force.bound),
           "force_max_exact": result.force.exact}
    if args.json:
        print_json(out)
        return 0
    unit = "Hz" if cfg.model.physical is not None else "per model time"
    for label, key, c0, c1 in (("before", "before", cfg.control.c0, cfg.control.c1),
                               ("after", "after", result.c0, result.c1)):
        gains = Scaling.gains_summary(cfg, c0, c1)
        print(f"{label}: c0 = {c0:.4g}, c1 = {c1:.4g} (model units) = "
              f"{gains['stiffness_N_per_m']:.4g} N/m, {gains['damping_Ns_per_m']:.4g} N s/m")
        for k, row in enumerate(out[key], 1):
            decay = "never" if row["decay_time_s"] is None else f"{row['decay_time_s']:.4g} s"
            print(f"  {k:3d}  {row['hz']:10.4g} {unit}  zeta {row['zeta']:9.3g}  2 % decay {decay}")
    print(f"max |U| from the initial condition: {out['max_abs_force_N']:.4g} N "
          f"(limit {out['force_limit_N']:.4g} N"
          + ("" if out["force_max_exact"] else f", over time.duration; energy bound "
             f"{out['force_bound_N']:.4g} N") + ")")
    return 0
