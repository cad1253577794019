"""``beamrig modes CONFIG``: natural frequencies and closed-loop eigenvalues."""

from __future__ import annotations

import argparse

import numpy as np

from .common import add_config_arguments, load_config, print_json


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "modes", help="natural frequencies (clamped base) and closed-loop eigenvalues",
        description="Modes of the discretised beam (element model), in model units "
                    "and in Hz when model.physical is given.")
    add_config_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--count", type=int, default=10, help="modes to print in the table (default 10)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..model.modes import clamped_frequencies, closed_loop_eigenvalues
    from ..units import Scaling

    cfg = load_config(args)
    eps, m, n = cfg.model.eps, cfg.model.base_mass, cfg.nodes
    omega = clamped_frequencies(eps, m, n)
    lam = closed_loop_eigenvalues(eps, m, n, cfg.control.c0, cfg.control.c1)
    scale = Scaling.from_config(cfg)
    out = {
        "clamped": omega.tolist(),
        "closed_loop": [[z.real, z.imag] for z in lam],
        "nodes": n,
        "slowest_decay_rate": float(-lam.real.max()),
    }
    if cfg.model.physical is not None:
        out["clamped_hz"] = [scale.frequency_to_hz(w) for w in omega]
        out["closed_loop_hz"] = [[z.real / (2 * np.pi * scale.time_s),
                                  z.imag / (2 * np.pi * scale.time_s)] for z in lam]
    if args.json:
        print_json(out)
        return 0
    print(f"{n} nodes, eps = {eps:g}, m = {m:g}, c0 = {cfg.control.c0:g}, c1 = {cfg.control.c1:g}")
    print("clamped-base natural frequencies (rad per model time unit):")
    for k, w in enumerate(omega[: args.count], 1):
        hz = f"  {scale.frequency_to_hz(w):.4g} Hz" if cfg.model.physical is not None else ""
        print(f"  {k:3d}  {w:12.6g}{hz}")
    upper = lam[lam.imag >= 0]
    print("closed-loop eigenvalues (re, im), lowest |im| first:")
    for z in upper[: args.count]:
        print(f"  {z.real:12.6g} {z.imag:+12.6g}j")
    print(f"slowest decay rate: {out['slowest_decay_rate']:.3g} (high modes' damping -> 0 with a base mass)")
    return 0
