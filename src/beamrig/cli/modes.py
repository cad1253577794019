"""``beamrig modes CONFIG``: natural frequencies and closed-loop modes (Hz, ζ, decay time)."""

from __future__ import annotations

import argparse

import numpy as np

from .common import add_config_arguments, load_config, print_json, warn_under_resolved


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "modes", help="natural frequencies (clamped base) and closed-loop modes",
        description="Modes of the discretised beam (element model), in model units "
                    "and in Hz when model.physical is given; closed-loop modes with their "
                    "damping ratio and 2 %% decay time, marked when above the loop's Nyquist "
                    "frequency (rig.rate_hz/2) or not converged in the grid (eigenvalue "
                    "within 1 %% of |lambda| on the grid of half the spacing).")
    add_config_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--count", type=int, default=10, help="modes to print in the table (default 10)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..errors import NumericsError

    try:
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported below
            return _run(args)
    except np.linalg.LinAlgError as exc:  # a valid but extreme parameter overflowed a matrix
        raise NumericsError(f"modes: {exc}: model.eps, model.base_mass, control.c0 or control.c1 "
                            "is too extreme for the model matrices") from exc


def _run(args: argparse.Namespace) -> int:
    from ..config import MAX_NODES
    from ..errors import BeamrigError
    from ..laws.loop import linear_loop, margins_or_reason
    from ..model import modes as M
    from ..rig.loop_config import rig_config
    from .tune import print_margins

    cfg = load_config(args)
    warn_under_resolved(cfg)
    eps, m, n = cfg.model.eps, cfg.model.base_mass, cfg.nodes
    c0, c1 = cfg.control.c0, cfg.control.c1
    model_omega = M.clamped_frequencies(eps, m, n)
    plant = cfg.plant is not None and bool(cfg.plant.beam_keys or cfg.plant.sensor.delay_s)
    lqr = cfg.control.law == "lqr"
    scale = cfg.scaling
    try:
        loop, margins = margins_or_reason(rig_config(cfg))  # the sampled loop as the rig runs it
    except BeamrigError as exc:  # a rate the loop cannot run at: modes goes on without margins
        loop, margins = None, {"error": str(exc)}
    if plant:  # the plant's modes (μ, tip mass, damping, drive lag, Padé delay); Coulomb left out
        omega = M.plant_clamped_frequencies(cfg)
        lam = M.plant_eigenvalues(cfg, c0, c1)
    else:
        omega = model_omega
        lam = M.closed_loop_eigenvalues(eps, m, n, c0, c1)
    if lqr:  # the LQG loop's modes: plant (its plant: effects), observer and law, sampled
        loop = linear_loop(rig_config(cfg)) if loop is None else loop  # (raises the reason)
        lam = loop.continuous()
        lam = lam[np.lexsort((lam.real, np.abs(lam.imag)))]
    modes = M.mode_list(lam)
    rows = M.describe(modes, scale)
    nyquist_hz = 0.5 * cfg.rig.rate_hz  # the loop's period is 1/rate s (model time × scale)
    checked = M.refined_nodes(n) <= MAX_NODES and not plant and not lqr
    ok = M.converged(eps, m, n, c0, c1, modes) if checked else np.zeros(modes.size, dtype=bool)
    for row, good in zip(rows, ok):
        row["above_nyquist"] = row["hz"] > nyquist_hz
        row["converged"] = bool(good) if checked else None
    out = {
        "clamped": omega.tolist(),
        "closed_loop": [[z.real, z.imag] for z in lam],
        "nodes": n,
        "slowest_decay_rate": float(-lam.real.max()),
        "nyquist_hz": nyquist_hz,
        "convergence_tolerance": M.CONVERGENCE_TOLERANCE,
        "law": cfg.control.law,
        "margins": margins,
    }
    if lqr and loop is not None:
        out["closed_loop_model"] = (f"sampled LQG loop at rig.rate_hz = {cfg.rig.rate_hz:g} Hz: plant, "
                                    f"{loop.f.shape[0]} observer states, law (lambda = ln z / dt)")
    if plant:
        out["model_clamped"] = model_omega.tolist()
        out["plant_effects"] = cfg.plant.beam_keys + (["plant.sensor.delay_s"] if cfg.plant.sensor.delay_s else [])
        out["delay_model"] = f"Pade [{M.PADE_ORDER}/{M.PADE_ORDER}]"
        out["nonlinear_left_out"] = [k for k in cfg.plant.beam_keys
                                     if k in ("plant.friction.coulomb_N", "plant.actuator.force_resolution")]
    if cfg.model.physical is not None:
        out["clamped_hz"] = [scale.frequency_to_hz(w) for w in omega]
        if plant:
            out["model_clamped_hz"] = [scale.frequency_to_hz(w) for w in model_omega]
        out["closed_loop_hz"] = [[scale.frequency_to_hz(z.real), scale.frequency_to_hz(z.imag)] for z in lam]
        out["closed_loop_modes"] = rows
    else:
        out["closed_loop_modes_model_units"] = rows  # hz = Im λ/2π per model time unit
    if args.json:
        print_json(out)
        return 0
    physical = cfg.model.physical is not None
    print(f"{n} nodes, eps = {eps:g}, m = {m:g}, "
          + (f"law lqr ({out['closed_loop_model']})" if lqr else f"c0 = {c0:g}, c1 = {c1:g}"))
    if plant:
        print(f"plant: {', '.join(out['plant_effects'])} (delay: {out['delay_model']}"
              + (f"; not linear, left out: {', '.join(out['nonlinear_left_out'])}" if out["nonlinear_left_out"] else "")
              + ")")
    print("clamped-base natural frequencies (rad per model time unit"
          + ("; plant, damped, and the controller's model" if plant else "") + "):")
    for k, w in enumerate(omega[: args.count], 1):
        hz = f"  {scale.frequency_to_hz(w):.4g} Hz" if physical else ""
        mod = f"   model {model_omega[k - 1]:12.6g}" if plant and k <= model_omega.size else ""
        print(f"  {k:3d}  {w:12.6g}{hz}{mod}")
    unit = "Hz" if physical else "per model time"
    why = "the LQG loop" if lqr else "the plant's model" if plant else "grid too fine"
    print(f"closed-loop modes ({unit}; * above the loop's Nyquist frequency {nyquist_hz:g} Hz, "
          f"? not converged in the grid{'' if checked else ' (not checked: ' + why + ')'}):")
    for k, (z, row) in enumerate(zip(modes[: args.count], rows), 1):
        decay = "never" if row["decay_time_s"] is None else f"{row['decay_time_s']:.4g} s"
        marks = ("*" if row["above_nyquist"] else " ") + ("?" if row["converged"] is False else " ")
        print(f"  {k:3d} {marks} {row['hz']:10.4g}  zeta {row['zeta']:9.3g}  2 % decay {decay:>10}"
              f"   ({z.real:.4g} {z.imag:+.4g}j)")
    print(f"slowest decay rate: {out['slowest_decay_rate']:.3g} (high modes' damping -> 0 with a base mass)")
    print_margins(out["margins"])
    return 0
