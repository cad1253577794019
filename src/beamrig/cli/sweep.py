"""``beamrig sweep CONFIG --vary KEY=START:STOP:N …``: a grid of simulate runs (or what-if replays)."""

from __future__ import annotations

import argparse
import sys

from .common import add_config_arguments, load_config, print_json

DEFAULT_METRIC = "settling_time_s"


def add_subparser(subparsers) -> None:
    parser = subparsers.add_parser(
        "sweep", help="a grid of simulate runs (or what-if replays) over config keys",
        description="Run one simulate (or, with --replay, one what-if replay) per grid point, "
                    "on local cores or a Dask cluster; table, best point, heatmaps.")
    add_config_arguments(parser)
    parser.add_argument("--vary", action="append", required=True, metavar="KEY=START:STOP:N",
                        help="a config key over N values from START to STOP, or KEY=V1,V2,… "
                             "(repeatable: the grid is every combination, the last key fastest)")
    parser.add_argument("--metric", default=DEFAULT_METRIC, metavar="NAME[:min|max]",
                        help=f"summary key that ranks the points (default {DEFAULT_METRIC}, smallest best)")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="local worker processes (default: every CPU)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT", type=scheduler_address,
                        help="run the points on this dask.distributed scheduler")
    parser.add_argument("--replay", metavar="LOG",
                        help="each point a what-if replay of LOG (CONFIG's keys over the logged config)")
    parser.add_argument("--out", metavar="DIR", help="write sweep.csv, sweep.json (and sweep.parquet)")
    parser.add_argument("--json", action="store_true", help="print the results as one JSON object")
    parser.add_argument("--plot", metavar="DIR", help="heatmaps of the metric when two keys vary")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..study import grid_points, parse_vary, run_grid
    from ..study.grid import check_keys
    from ..study.points import ReplayPoint, SimulatePoint
    from ..study.table import best_point, document, parse_metric, write_tables

    metric, sense = parse_metric(args.metric)
    axes = [parse_vary(text) for text in args.vary]
    points = grid_points(axes)
    keys = [a.key for a in axes]
    if args.replay:
        from .. import config
        task = ReplayPoint(args.replay, config.apply_overrides(_raw(args.config), args.set))
    else:
        cfg = load_config(args)
        check_keys(cfg, axes)
        task = SimulatePoint(cfg)
    progress = _progress_bar if sys.stderr.isatty() and not args.json else None
    rows = run_grid(task, points, workers=args.workers, scheduler=args.scheduler, progress=progress)
    if progress is not None:
        print(file=sys.stderr)
    best = best_point(rows, metric, sense)
    failed = [r for r in rows if "error" in r]
    doc = document(keys, rows, metric=metric, best=best, failed=len(failed))
    if args.out:
        doc["files"] = [str(p) for p in write_tables(args.out, keys, rows, doc)]
    if args.plot:
        from ..study.plot import heatmaps
        doc["figures"] = [str(p) for p in heatmaps(args.plot, axes, rows, [metric])]
    if args.json:
        print_json(doc)
    else:
        _print_table(keys, rows, metric, best)
        for name in ("files", "figures"):
            for path in doc.get(name, []):
                print(f"wrote {path}")
    return 1 if failed and len(failed) == len(rows) else 0


def _raw(spec: str) -> dict:
    """``--replay``: CONFIG is a partial override of the logged config (``-`` for none)."""
    from .. import config
    return {} if spec in ("-", "none") else config.read_raw(spec)


def _progress_bar(done: int, total: int) -> None:
    width = 30
    filled = round(width * done / total)
    print(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total}", end="", file=sys.stderr, flush=True)


def _print_table(keys: list[str], rows: list[dict], metric: str, best: dict | None) -> None:
    head = [*keys, metric]
    print("  ".join(f"{h:>16}" for h in head))
    for row in rows:
        cells = [_cell(row["values"][k]) for k in keys]
        cells.append(_cell(row.get(metric)) if "error" not in row else "failed")
        print("  ".join(f"{c:>16}" for c in cells) + (f"  error: {row['error']}" if "error" in row else ""))
    if best is None:
        print(f"best: none ({metric} not finite at any point)")
    else:
        values = ", ".join(f"{k}={_cell(v)}" for k, v in best["values"].items())
        print(f"best: {values} ({metric} {_cell(best[metric])})")


def _cell(value) -> str:
    if value is None:
        return "-"
    return f"{value:.6g}" if isinstance(value, float) else str(value)


#: Address schemes a dask.distributed client connects with.
SCHEDULER_SCHEMES = ("tcp", "tls", "ucx", "ws", "wss", "inproc")


def scheduler_address(text: str) -> str:
    """``--scheduler``: ``tcp://HOST:PORT`` (or another dask scheme), never a web address."""
    import argparse

    scheme, sep, rest = text.partition("://")
    if sep and scheme.lower() not in SCHEDULER_SCHEMES:
        hint = (" (that is the dashboard's web address; the scheduler's is tcp://HOST:8786)"
                if scheme.lower() in ("http", "https") else "")
        raise argparse.ArgumentTypeError(
            f"{text!r}: not a dask scheduler address: {scheme}:// is not one of "
            f"{', '.join(s + '://' for s in SCHEDULER_SCHEMES)}{hint}")
    if not (rest if sep else text).strip(":/"):
        raise argparse.ArgumentTypeError(f"{text!r}: no host in the scheduler address")
    return text
