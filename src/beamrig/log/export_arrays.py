"""A log's channels as named columns for array tools: MATLAB ``.mat`` and Parquet.

Column names carry the unit (``t_s``, ``w0_m``, ``u_n``, ``lateness_us``; model-unit
fields end in ``_model``, counts and flags have none) so a column is never read in
the wrong unit; each column also has its unit and description beside it (MAT: the
channel struct's ``units`` and ``descriptions``; Parquet: the field metadata).

- **MAT** (``scipy.io.savemat``, version 5, compressed): one struct per channel —
  ``step``, ``can_rx``, ``can_tx``, ``shape``, ``events`` — with one N×1 column per
  field (N×8 ``data`` of the frames, N×n ``w_hat_model`` of the shape), and ``run``
  with the config (``config_json``), the source file and the ``beamrig`` metadata.
- **Parquet** (``pyarrow``, the ``parquet`` extra): the ``/step`` table, one row per
  cycle, every field in its own type; the schema metadata holds ``beamrig.config``
  (JSON), ``beamrig.source`` and ``beamrig.metadata`` (JSON).  Frames: ``candump``/``asc``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import BeamrigError
from .reader import LogContents
from .schema import STEP_FIELDS

#: The name suffix of each unit of the Step fields.
UNIT_SUFFIX = {"s": "_s", "m": "_m", "rad": "_rad", "m/s": "_mps", "N": "_n", "µs": "_us",
               "model": "_model", "": ""}
_STEP_FIELD = {f.name: f for f in STEP_FIELDS}
_MAT_NAME = re.compile(r"[^A-Za-z0-9_]")


class Column(NamedTuple):
    name: str  #: with the unit suffix
    unit: str  #: SI unit, ``model`` (the paper's nondimensional units) or "" (count, flag)
    description: str
    values: np.ndarray


def unit_name(name: str, unit: str) -> str:
    """``name`` with its unit's suffix unless it ends in it already (``t`` → ``t_s``)."""
    suffix = UNIT_SUFFIX.get(unit, "")
    return name if name.endswith(suffix) else name + suffix


def step_columns(contents: LogContents) -> list[Column]:
    """``log_time_ns`` and every Step field of the file's own schema (older logs' too)."""
    steps = contents.steps
    columns = [Column("log_time_ns", "ns", "log time, ns since the Unix epoch",
                      steps.log_time_ns.astype(np.int64))]
    for name in steps.fields:
        field = _STEP_FIELD.get(name)
        unit, doc = (field.unit, field.doc) if field else ("", "")
        columns.append(Column(unit_name(name, unit), unit, doc, np.ascontiguousarray(steps.data[name])))
    return columns


def frame_columns(contents: LogContents, direction: str) -> list[Column]:
    series = contents.frames[direction]
    f = series.data
    return [
        Column("log_time_ns", "ns", "log time, ns since the Unix epoch", series.log_time_ns.astype(np.int64)),
        Column("stamp_s", "s", "the frame's own (driver) timestamp, s; 0: none",
               f["sec"].astype(np.float64) + f["nanosec"].astype(np.float64) * 1e-9),
        Column("id", "", "CAN identifier", f["id"].copy()),
        Column("is_rtr", "", "remote frame", f["is_rtr"].copy()),
        Column("is_extended", "", "29-bit identifier", f["is_extended"].copy()),
        Column("is_error", "", "error frame", f["is_error"].copy()),
        Column("dlc", "", "data length code", f["dlc"].copy()),
        Column("data", "", "payload bytes (row k: frame k; beyond dlc: 0)",
               np.ascontiguousarray(f["data"]).reshape(-1, 8)),
    ]


def shape_columns(contents: LogContents) -> list[Column]:
    shapes = contents.shapes
    x = np.zeros(0) if contents.shape_x is None else np.asarray(contents.shape_x, np.float64)
    return [Column("log_time_ns", "ns", "log time, ns since the Unix epoch", shapes.log_time_ns.astype(np.int64)),
            Column("w_hat_model", "model", "observer ŵ at x (row k: message k)",
                   np.asarray(shapes.data, np.float64).reshape(-1, x.size)),
            Column("x_model", "model", "grid positions (tip 0, base 1)", x)]


def event_columns(contents: LogContents) -> list[Column]:
    events = contents.events

    def strings(values: Iterable[str]) -> np.ndarray:
        values = list(values)
        out = np.empty(len(values), dtype=object)
        out[:] = values
        return out

    return [Column("log_time_ns", "ns", "log time, ns since the Unix epoch",
                   np.array([e.log_time_ns for e in events], np.int64)),
            Column("level", "", "debug, info, warning, error, fatal", strings(e.level for e in events)),
            Column("name", "", "event name", strings(e.name for e in events)),
            Column("message", "", "event text", strings(e.message for e in events))]


def channel_columns(contents: LogContents) -> dict[str, list[Column]]:
    """Every channel of the log as columns: the MAT file's structs, by name."""
    return {"step": step_columns(contents), "can_rx": frame_columns(contents, "rx"),
            "can_tx": frame_columns(contents, "tx"), "shape": shape_columns(contents),
            "events": event_columns(contents)}


def _mat_key(key: str) -> str:
    key = _MAT_NAME.sub("_", key)
    return key if key[:1].isalpha() else "k_" + key


def write_mat(contents: LogContents, path: str | Path) -> int:
    """Write every channel as a MAT-file struct (see the module docstring); returns rows."""
    from scipy.io import savemat

    structs: dict[str, dict[str, object]] = {}
    rows = 0
    for channel, columns in channel_columns(contents).items():
        struct: dict[str, object] = {c.name: c.values.reshape(-1, 1) if c.values.ndim == 1 else c.values
                  for c in columns}
        struct["units"] = {c.name: c.unit for c in columns}
        struct["descriptions"] = {c.name: c.description for c in columns}
        structs[channel] = struct
        rows += len(columns[0].values)
    structs["run"] = {
        "source": str(contents.path),
        "config_json": json.dumps(contents.config) if contents.config is not None else "",
        "beamrig": {_mat_key(k): v for k, v in contents.metadata.get("beamrig", {}).items()},
    }
    with open(path, "wb") as out:
        savemat(out, structs, do_compression=True, oned_as="column", long_field_names=True)
    return rows


def write_parquet(contents: LogContents, path: str | Path) -> int:
    """Write the ``/step`` table as Parquet (see the module docstring); returns rows."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ModuleNotFoundError as exc:
        raise BeamrigError("--format parquet needs pyarrow: pip install 'beamrig[parquet]'") from exc
    columns = step_columns(contents)
    fields = [pa.field(c.name, pa.from_numpy_dtype(c.values.dtype),
                       metadata={"unit": c.unit, "description": c.description}) for c in columns]
    metadata = {"beamrig.source": str(contents.path),
                "beamrig.config": json.dumps(contents.config),
                "beamrig.metadata": json.dumps(contents.metadata.get("beamrig", {}))}
    table = pa.Table.from_arrays([pa.array(c.values) for c in columns],
                                 schema=pa.schema(fields, metadata=metadata))
    pq.write_table(table, path)
    return int(table.num_rows)  # (pyarrow is untyped)
