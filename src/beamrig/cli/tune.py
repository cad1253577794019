"""``beamrig tune CONFIG``: passivity gains (or, ``--law lqr``, LQR weights) that make the slowest
of the first K modes decay fastest; both with the sampled loop's gain and delay margins."""

from __future__ import annotations

import argparse

import numpy as np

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
    parser.add_argument("--law", choices=("passivity", "lqr"), default=None,
                        help="the law to tune: passivity gains c0, c1 or the LQR's weights "
                             "control.lqr.r, q_base (default: the config's control.law)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=run)


def _margins(cfg, overrides: dict) -> dict:
    """The sampled loop's margins at the actuator for ``cfg`` with ``overrides`` at rig.rate_hz."""
    from ..config import replaced
    from ..laws.loop import margins_or_reason
    from ..rig.loop_config import rig_config

    from ..errors import BeamrigError

    try:
        return margins_or_reason(rig_config(replaced(cfg, overrides)))[1]
    except BeamrigError as exc:
        return {"error": str(exc)}


def run(args: argparse.Namespace) -> int:
    from ..model.modes import describe
    from ..model.sampled import SampledLoop, base_mode_index
    from ..model.tuning import tune, tuned_sampled
    from ..units import Scaling

    cfg = load_config(args)
    if (args.law or cfg.control.law) == "lqr":
        return _run_lqr(args, cfg)
    result = tune(cfg, args.modes)
    scale = cfg.scaling
    loop = SampledLoop(cfg.model.eps, cfg.model.base_mass, cfg.nodes, result.period)

    def rows(c0: float, c1: float) -> list[dict]:
        """The tuned modes of the sampled loop, the base's labelled, beam modes numbered."""
        lam_s, lam_c = tuned_sampled(loop, c0, c1, args.modes)
        base = base_mode_index(cfg.model.eps, cfg.model.base_mass, cfg.nodes, c0, c1, lam_c)
        out, beam = [], 0
        for k, row in enumerate(describe(lam_s, scale)):
            if k == base or (lam_c[k].imag == 0.0 and lam_c[base].imag == 0.0):
                row["mode"] = "base"
            else:
                beam += 1
                while beam in result.excluded_modes:
                    beam += 1
                row["mode"] = f"beam {beam}"
            out.append(row)
        return out

    nyquist_hz = cfg.rig.rate_hz / 2.0
    out = {**Scaling.gains_summary(cfg, result.c0, result.c1),
           "before": rows(cfg.control.c0, cfg.control.c1), "after": rows(result.c0, result.c1),
           "rate_hz": result.rate_hz, "nyquist_hz": nyquist_hz,
           "excluded_modes": list(result.excluded_modes), "sampled": True,
           "sampled_spectral_radius": loop.spectral_radius(result.c0, result.c1),
           "modes": result.modes, "objective": "slowest decay rate",
           "slowest_decay_rate_per_s_before": scale.rate_to_si(result.decay_rate_before),
           "slowest_decay_rate_per_s": scale.rate_to_si(result.decay_rate),
           "max_abs_force": result.force.max_abs_force,
           "max_abs_force_N": scale.force_to_si(result.force.max_abs_force),
           "force_bound_N": scale.force_to_si(result.force.bound),
           "force_max_exact": result.force.exact, "law": "passivity",
           "margins": _margins(cfg, {"control.c0": result.c0, "control.c1": result.c1,
                                     "control.law": "passivity"})}
    if args.json:
        print_json(out)
        return 0
    unit = "Hz" if cfg.model.physical is not None else "per model time"
    print(f"designed for the sampled loop at rig.rate_hz = {result.rate_hz:g} Hz "
          f"(Nyquist {nyquist_hz:g} Hz, force held over each period)")
    if result.excluded_modes:
        print(f"warning: beam mode{'s' if len(result.excluded_modes) > 1 else ''} "
              f"{', '.join(map(str, result.excluded_modes))} above the loop's Nyquist frequency: "
              "the sampled loop cannot damp them, they are not in the objective (raise rig.rate_hz)")
    for label, key, c0, c1 in (("before", "before", cfg.control.c0, cfg.control.c1),
                               ("after", "after", result.c0, result.c1)):
        gains = Scaling.gains_summary(cfg, c0, c1)
        print(f"{label}: c0 = {c0:.4g}, c1 = {c1:.4g} (model units) = "
              f"{gains['stiffness_N_per_m']:.4g} N/m, {gains['damping_Ns_per_m']:.4g} N s/m")
        for row in out[key]:
            decay = "never" if row["decay_time_s"] is None else f"{row['decay_time_s']:.4g} s"
            print(f"  {row['mode']:<7} {row['hz']:10.4g} {unit}  zeta {row['zeta']:9.3g}  2 % decay {decay}")
    if out["sampled_spectral_radius"] >= 1.0:
        print(f"warning: with these gains the sampled loop has a mode that does not decay "
              f"(|z| = {out['sampled_spectral_radius']:.6g} >= 1: an aliased high mode the grid "
              "has, which the beam's own damping must take)")
    print(f"max |U| from the initial condition: {out['max_abs_force_N']:.4g} N "
          f"(limit {out['force_limit_N']:.4g} N"
          + ("" if out["force_max_exact"] else f", over time.duration; energy bound "
             f"{out['force_bound_N']:.4g} N") + ")")
    print_margins(out["margins"])
    return 0


def print_margins(m: dict) -> None:
    """One line of :func:`beamrig.laws.loop.margins_summary`'s block (``modes`` prints it too)."""
    if "error" in m:
        print(f"margins at the actuator: not computed ({m['error']})")
        return
    if not m["loop_stable"]:
        gain = f"none: the loop has a growing mode (|z| = {m['loop_spectral_radius']:.6g})"
    elif m["gain_margin"] is None:
        gain = f"beyond x {m['gain_search'][1]:g}"
    else:
        gain = f"x {m['gain_margin']:.4g} ({m['gain_margin_db']:.3g} dB)"
    delay = ("none (|T| < 1 at every frequency)" if m["delay_margin_s"] is None
             else f"{m['delay_margin_s']:.4g} s at {m['crossover_hz']:.4g} Hz")
    print(f"margins at the actuator (sampled loop): gain {gain}, delay {delay}")


def _run_lqr(args: argparse.Namespace, cfg) -> int:
    from ..laws.loop import margins_summary
    from ..laws.tuning import tune_lqr
    from ..model.modes import describe, mode_list
    from ..rig.loop_config import rig_config

    from ..config import replaced

    rig = rig_config(replaced(cfg, {"control.law": "lqr"}))
    result = tune_lqr(rig, args.modes)
    scale = cfg.scaling
    lam = result.loop.continuous()
    band = lam[np.abs(lam.imag) <= np.pi / rig.time.dt]
    before = result.decay_rate_before
    out = {"law": "lqr", "q_modes": result.q_modes, "q_base": result.q_base, "r": result.r,
           "lqr_modes": result.lqr_modes, "modes": result.modes, "objective": "slowest decay rate",
           "rate_hz": rig.rig.rate_hz, "sampled": True,
           "sampled_spectral_radius": result.spectral_radius,
           "slowest_decay_rate_per_s_before": None if not np.isfinite(before) else scale.rate_to_si(before),
           "slowest_decay_rate_per_s": scale.rate_to_si(result.decay_rate),
           "max_abs_force": result.max_abs_force,
           "max_abs_force_N": scale.force_to_si(result.max_abs_force),
           "force_limit_N": scale.force_to_si(cfg.control.force_limit),
           "force_max_exact": False, "evaluations": result.evaluations,
           "after": describe(mode_list(band), scale)[: 2 * args.modes + 4],
           "margins": margins_summary(result.loop, result.margins, scale)}
    if args.json:
        print_json(out)
        return 0
    print(f"LQR weights for the sampled loop at rig.rate_hz = {out['rate_hz']:g} Hz "
          f"(K = {result.lqr_modes} modes in the design, the first {result.modes} in the objective):")
    print(f"  control.lqr.q_modes = {result.q_modes:.4g}, q_base = {result.q_base:.4g}, r = {result.r:.4g}")
    decay = scale.rate_to_si(result.decay_rate)
    print(f"  slowest decay rate {decay:.4g}/s (2 % in {np.log(50.0) / decay:.4g} s); before: "
          + ("a growing mode" if out["slowest_decay_rate_per_s_before"] is None
             else f"{out['slowest_decay_rate_per_s_before']:.4g}/s"))
    print(f"  max |U| from the initial condition: {out['max_abs_force_N']:.4g} N (limit "
          f"{out['force_limit_N']:.4g} N, unsaturated linear loop over time.duration)")
    print_margins(out["margins"])
    return 0
