"""``beamrig robustness CONFIG --vary KEY=START:STOP:N …``: how much plant non-ideality the loop tolerates."""

from __future__ import annotations

import argparse
import sys

from .common import add_config_arguments, load_config, print_json


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "robustness", help="closed-loop runs over a grid of plant (or any) keys: stability and settling",
        description="One closed-loop run per grid point (in parallel on local cores): settling "
                    "time, max |U|, final energy ratio, stable or not, the plant's closed-loop "
                    "spectral abscissa where it is linear, and along each key where the loop "
                    "stops being stable and where settling takes twice the nominal run's time.")
    add_config_arguments(parser)
    parser.add_argument("--vary", action="append", required=True, metavar="KEY=START:STOP:N",
                        help="a config key over N values from START to STOP, or KEY=V1,V2,… "
                             "(repeatable: every combination, the last key fastest)")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="local worker processes (default: every CPU)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--plot", metavar="DIR", help="draw the stability map into DIR")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..study import grid_points, parse_vary, run_grid
    from ..study.grid import check_keys
    from ..study.robustness import METRICS, RobustnessPoint, boundaries, point_metrics

    cfg = load_config(args)
    axes = [parse_vary(text) for text in args.vary]
    points = grid_points(axes)
    check_keys(cfg, axes)
    keys = [a.key for a in axes]
    nominal = point_metrics(cfg)
    progress = _progress if sys.stderr.isatty() and not args.json else None
    rows = run_grid(RobustnessPoint(cfg), points, workers=args.workers, progress=progress)
    if progress is not None:
        print(file=sys.stderr)
    points_out = [{"values": r["values"], **({"error": r["error"]} if "error" in r else {}),
                   **{m: r.get(m) for m in METRICS}} for r in rows]
    doc = {"keys": keys, "points": points_out, "nominal": nominal,
           "boundary": boundaries(keys, rows, nominal.get("settling_time_s"))}
    if args.plot:
        from ..study.plot import heatmaps
        from ..study.robustness_plot import robustness_map

        doc["figures"] = [str(p) for p in robustness_map(args.plot, axes, rows, nominal)]
        if len([a for a in axes if len(a.values) > 1]) == 2:
            doc["figures"] += [str(p) for p in heatmaps(args.plot, axes, rows, ["settling_time_s"])]
    if args.json:
        print_json(doc)
    else:
        _print(keys, points_out, doc)
    failed = [r for r in rows if "error" in r]
    return 1 if failed and len(failed) == len(rows) else 0


def _progress(done: int, total: int) -> None:
    print(f"\r{done}/{total} points", end="", file=sys.stderr, flush=True)


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _print(keys: list[str], points: list[dict], doc: dict) -> None:
    nominal = doc["nominal"]
    print(f"nominal: settling {_cell(nominal['settling_time_s'])} s, stable {_cell(nominal['stable'])}, "
          f"spectral abscissa {_cell(nominal['spectral_abscissa'])}")
    head = [*keys, "settling_s", "max|U|", "E(T)/E(0)", "stable", "abscissa"]
    print("  ".join(f"{h:>14}" for h in head))
    for p in points:
        cells = [_cell(p["values"][k]) for k in keys]
        cells += [_cell(p[m]) for m in ("settling_time_s", "max_abs_force", "energy_ratio", "stable",
                                        "spectral_abscissa")]
        print("  ".join(f"{c:>14}" for c in cells) + (f"  error: {p['error']}" if "error" in p else ""))
    for b in doc["boundary"]:
        fixed = ", ".join(f"{k}={_cell(v)}" for k, v in b["fixed"].items())
        pairs = lambda changes: ", ".join(f"{_cell(a)}..{_cell(b)}" for a, b in changes) or "none"  # noqa: E731
        print(f"{b['key']}{' (' + fixed + ')' if fixed else ''}: stability changes between "
              f"{pairs(b['stability_changes'])}; settling crosses 2x nominal between "
              f"{pairs(b['settling_2x_changes'])}")
    for path in doc.get("figures", []):
        print(f"wrote {path}")
