"""``beamrig kernel CONFIG``: solve (or load) the observer gain kernel, print or plot it."""

from __future__ import annotations

import argparse

from .common import add_config_arguments, load_config, print_json, print_table


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "kernel", help="observer gain kernel p(x, y): p(x,0), p_y(x,0), p(0,0)",
        description="Solve the backstepping observer's gain kernel for the configured ε and "
                    "grid (cached on disk), and print or plot the gains.")
    add_config_arguments(parser)
    parser.add_argument("--json", action="store_true",
                        help='print {"x", "p_x0", "py_x0", "p00", ...} as one JSON object')
    parser.add_argument("--plot", metavar="DIR",
                        help="write the paper's figs. 3, 4 and the surface p(x, y) as PNG into DIR")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..observer.kernel import solve_kernel  # numba import deferred to here

    cfg = load_config(args)
    kernel = solve_kernel(cfg.model.eps, cfg.grid.dx, cfg.observer.kernel_method,
                          max_gain=cfg.observer.max_gain)
    figures = []
    if args.plot:
        from ..plots import plot_kernel
        figures = [str(p) for p in plot_kernel(kernel, args.plot)]
    if args.json:
        print_json({"x": kernel.x, "p_x0": kernel.p_x0, "py_x0": kernel.py_x0,
                    "p00": kernel.p00, "py00": float(kernel.py_x0[0]), "eps": kernel.eps,
                    "dx": kernel.dx, "nodes": kernel.nodes, "method": kernel.method,
                    "gain": kernel.gain, "max_gain": kernel.max_gain, "figures": figures})
        return 0
    print_table({"eps": kernel.eps, "nodes": kernel.nodes, "method": kernel.method,
                 "p(0,0)": kernel.p00, "p_y(0,0)": float(kernel.py_x0[0]),
                 "max gain": kernel.gain, "max_gain bound": kernel.max_gain})
    print()
    print(f"{'x':>8}  {'p(x,0)':>12}  {'p_y(x,0)':>12}")
    step = max(1, (kernel.nodes - 1) // 10)
    for i in range(0, kernel.nodes, step):
        print(f"{kernel.x[i]:8.4f}  {kernel.p_x0[i]:12.6g}  {kernel.py_x0[i]:12.6g}")
    if figures:
        print(f"figures written to {args.plot}/")
    return 0
