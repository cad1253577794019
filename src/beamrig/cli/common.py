"""Argument helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from .. import config


def add_config_arguments(parser: argparse.ArgumentParser, *, required: bool = True) -> None:
    """CONFIG positional (a YAML path or ``embedded:NAME``) and repeatable ``--set``."""
    if required:
        parser.add_argument("config", metavar="CONFIG",
                            help="YAML config file, or embedded:NAME for a shipped one")
    add_set_argument(parser)


def add_set_argument(parser: argparse.ArgumentParser) -> None:
    """The repeatable ``--set KEY.PATH=VALUE`` every subcommand with a config takes."""
    parser.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                        help="override one config key, the value parsed as YAML (repeatable), "
                             "e.g. --set control.c1=2.0")


def positive(text: str) -> float:
    """argparse type: a finite number > 0 (``--rate``, ``--duration``)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {config.quote(text)}")
    return value


def load_config(args: argparse.Namespace, default: str | None = None) -> config.Config:
    path = getattr(args, "config", None) or default
    return config.load(path, args.set)


def _clean(value: Any) -> Any:
    """JSON-safe: NaN/inf become null, numpy scalars become Python numbers."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, "tolist"):
        return _clean(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def print_json(obj: Any) -> None:
    json.dump(_clean(obj), sys.stdout, allow_nan=False)
    sys.stdout.write("\n")


def print_table(rows: dict[str, Any]) -> None:
    width = max(len(k) for k in rows)
    for key, value in rows.items():
        text = f"{value:.6g}" if isinstance(value, float) else str(value)
        print(f"{key:<{width}}  {text}")


def warn_under_resolved(cfg: config.Config, announce=None, **kwargs: Any) -> None:
    """Print ``warning: …`` (stderr) for modes the energy scheme's Δt under-resolves."""
    from ..model.resolution import under_resolved

    for line in under_resolved(cfg, **kwargs):
        (announce or (lambda text: print(text, file=sys.stderr)))(f"warning: {line}")
