"""A study's results: the columns, CSV / Parquet / JSON files, and the best point."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

from ..errors import ConfigError


def columns(keys: list[str], rows: list[dict[str, Any]]) -> list[str]:
    """The varied keys, then every scalar summary key in first-seen order, ``error`` last."""
    seen: dict[str, None] = {}
    for row in rows:
        for name, value in row.items():
            if name not in ("values", "error") and not isinstance(value, (dict, list)):
                seen.setdefault(name, None)
    return [*keys, *seen, "error"]


def flat_rows(keys: list[str], rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One flat dict per point, every column present (missing: None)."""
    names = columns(keys, rows)
    out = []
    for row in rows:
        flat = {**row["values"], **{k: v for k, v in row.items() if k != "values"}}
        out.append({name: flat.get(name) for name in names})
    return out


def document(keys: list[str], rows: list[dict[str, Any]], **extra: Any) -> dict[str, Any]:
    """The ``--json`` document: ``{"keys": […], "points": [{"values": {…}, …}], …extra}``."""
    return {"keys": list(keys), "points": rows, **extra}


def write_tables(outdir: str | Path, keys: list[str], rows: list[dict[str, Any]],
                 doc: dict[str, Any]) -> list[Path]:
    """``sweep.csv``, ``sweep.json`` and, if pyarrow is installed, ``sweep.parquet``."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    flat = flat_rows(keys, rows)
    names = columns(keys, rows)
    written = [outdir / "sweep.csv", outdir / "sweep.json"]
    with open(written[0], "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=names)
        writer.writeheader()
        writer.writerows([{k: ("" if v is None else repr(v) if isinstance(v, float) else v)
                           for k, v in row.items()} for row in flat])
    written[1].write_text(json.dumps(_json_safe(doc), allow_nan=False) + "\n")
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ModuleNotFoundError:
        return written
    table = pa.Table.from_pylist([{k: _parquet_safe(v) for k, v in row.items()} for row in flat])
    pq.write_table(table, outdir / "sweep.parquet")
    return [*written, outdir / "sweep.parquet"]


def parse_metric(text: str) -> tuple[str, str]:
    """``NAME`` (smallest is best) or ``NAME:min`` / ``NAME:max``."""
    name, _, sense = text.partition(":")
    sense = sense or "min"
    if not name or sense not in ("min", "max"):
        raise ConfigError(f"--metric: {text[:80]!r} is not NAME, NAME:min or NAME:max")
    return name, sense


def best_point(rows: list[dict[str, Any]], metric: str, sense: str = "min") -> dict[str, Any] | None:
    """The point with the best finite ``metric`` (None if no point has one).

    Raises ConfigError if no row, failed or not, has the metric at all (a typo).
    """
    ok = [r for r in rows if "error" not in r]
    if ok and not any(metric in r for r in ok):
        known = ", ".join(k for k, v in ok[0].items() if isinstance(v, (int, float)) and k != "values")
        raise ConfigError(f"--metric: {metric!r} is not in the summary (numbers: {known})")
    scored = [r for r in ok if isinstance(r.get(metric), (int, float)) and math.isfinite(r[metric])]
    if not scored:
        return None
    pick = min if sense == "min" else max
    return pick(scored, key=lambda r: r[metric])


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _parquet_safe(value: Any) -> Any:
    return value if value is None or isinstance(value, (bool, int, float, str)) else str(value)
