"""Live-only channels: what a Foxglove client gets of ``/step`` beyond one sample per window.

A live client cannot take 1 kHz ``/step`` messages one by one, and one message per
20 ms window (the first) aliases: the aluminium strip's 41 Hz mode showed at ≈ 9 Hz.
So each window of ``/step`` records is also sent as

- ``/live/step_envelope`` (``beamrig_msgs/msg/StepEnvelope``): the window's sample
  count and, for every ``/step`` field ``f``, ``f_min``, ``f_max`` and ``f_mean``
  (float64): the band a plot must show — a 41 Hz swing stays a swing, never a slow wave;
- ``/live/step_batch`` (``beamrig_msgs/msg/StepBatch``): every record of the window, one
  sequence per field (the field's own type), for a client that plots every sample
  (Foxglove: y ``/live/step_batch.w0_m[:]`` against x ``/live/step_batch.t[:]``).

Both are generated from :data:`~beamrig.log.schema.STEP_FIELDS`, so a new ``/step``
field appears in them too.  They are never in the MCAP file (it has every ``/step``).
"""

from __future__ import annotations

import struct

import numpy as np

from .schema import (CDR_HEADER, STEP_FIELDS, Field, Topic, struct_layout, msgdef,
                     record_dtype)

ENVELOPE_SCHEMA_NAME = "beamrig_msgs/msg/StepEnvelope"
BATCH_SCHEMA_NAME = "beamrig_msgs/msg/StepBatch"

#: ``samples`` then min, max and mean of every Step field (float64, the field's unit).
ENVELOPE_FIELDS: tuple[Field, ...] = (
    Field("samples", "uint32", "", "/step records in this window"),
    *(Field(f"{f.name}_{stat}", "float64", f.unit, f"{stat} of {f.name} over the window")
      for f in STEP_FIELDS for stat in ("min", "max", "mean")))
ENVELOPE_MSGDEF = msgdef(ENVELOPE_FIELDS)
_ENVELOPE_STRUCT = struct.Struct("<4s" + struct_layout(ENVELOPE_FIELDS)[0][1:])
ENVELOPE_DTYPE = record_dtype(ENVELOPE_FIELDS)
BATCH_MSGDEF = "".join(f"{f.ros_type}[] {f.name}\n" for f in STEP_FIELDS)

LIVE_TOPICS: tuple[Topic, ...] = (
    Topic("/live/step_envelope", ENVELOPE_SCHEMA_NAME, "ros2msg", ENVELOPE_MSGDEF, "cdr"),
    Topic("/live/step_batch", BATCH_SCHEMA_NAME, "ros2msg", BATCH_MSGDEF, "cdr"),
)

_NP_TYPES = {f.name: np.dtype(record_dtype((f,))[f.name]) for f in STEP_FIELDS}


def encode_envelope(rows: np.ndarray) -> bytes:
    """The StepEnvelope of a window's ``/step`` rows (a STEP_DTYPE array, ≥ 1 row).

    NaN stays NaN (a field not measured in the window is not invented)."""
    values: list[float] = []
    with np.errstate(invalid="ignore"):
        for f in STEP_FIELDS:
            column = rows[f.name].astype(np.float64)
            values += (column.min(), column.max(), column.mean())
    return _ENVELOPE_STRUCT.pack(CDR_HEADER, rows.size, *values)


def encode_batch(rows: np.ndarray) -> bytes:
    """The StepBatch of a window's ``/step`` rows: per field a CDR sequence (``uint32``
    count aligned to 4, then the elements aligned to their size)."""
    parts, offset = [CDR_HEADER], 0
    for f in STEP_FIELDS:
        column = np.ascontiguousarray(rows[f.name], dtype=_NP_TYPES[f.name])
        pad = -offset % 4
        parts.append(b"\0" * pad + struct.pack("<I", column.size))
        offset += pad + 4
        pad = -offset % column.itemsize if column.size else 0
        parts += (b"\0" * pad, column.tobytes())
        offset += pad + column.nbytes
    return b"".join(parts)


def decode_batch(payload: bytes) -> dict[str, np.ndarray]:
    """Field name → array of one StepBatch payload (the inverse of :func:`encode_batch`)."""
    out, pos = {}, len(CDR_HEADER)
    for f in STEP_FIELDS:
        pos += -(pos - len(CDR_HEADER)) % 4
        (n,) = struct.unpack_from("<I", payload, pos)
        pos += 4
        dtype = _NP_TYPES[f.name]
        if n:
            pos += -(pos - len(CDR_HEADER)) % dtype.itemsize
        out[f.name] = np.frombuffer(payload, dtype, n, pos)
        pos += n * dtype.itemsize
    return out
