"""Export a log's signals (CSV of ``/step``) or raw frames (candump, Vector ASC)."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import TextIO

import can

from .reader import LogContents

FORMATS = ("csv", "candump", "asc")
SUFFIX = {"csv": ".csv", "candump": ".log", "asc": ".asc"}


def export_steps_csv(contents: LogContents, out: TextIO) -> int:
    """One row per ``/step`` record: ``log_time_ns`` and every Step field; returns rows."""
    steps = contents.steps
    names = steps.data.dtype.names
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(("log_time_ns", *names))
    columns = [steps.log_time_ns.tolist()] + [steps.data[n].astype(
        int if steps.data[n].dtype == bool else steps.data[n].dtype).tolist() for n in names]
    writer.writerows(zip(*columns))
    return len(steps)


def frame_messages(contents: LogContents, channel: str) -> list[can.Message]:
    """``/can/rx`` and ``/can/tx`` merged in log-time order as ``can.Message``.

    Timestamps are the frames' ``header.stamp`` (the driver's clock for received
    frames); ``is_rx`` tells the direction.
    """
    rows = []
    for direction, series in contents.frames.items():
        for t, f in zip(series.log_time_ns.tolist(), series.data):
            rows.append((t, can.Message(
                timestamp=int(f["sec"]) + int(f["nanosec"]) / 1e9,
                arbitration_id=int(f["id"]), is_extended_id=bool(f["is_extended"]),
                is_remote_frame=bool(f["is_rtr"]), is_error_frame=bool(f["is_error"]),
                dlc=int(f["dlc"]), data=bytes(f["data"][:min(int(f["dlc"]), 8)]),
                is_rx=direction == "rx", channel=channel)))
    rows.sort(key=lambda row: row[0])
    return [msg for _, msg in rows]


def export(contents: LogContents, fmt: str, path: Path) -> int:
    """Write ``contents`` to ``path`` as ``fmt``; returns the number of rows or frames."""
    if fmt == "csv":
        with open(path, "w", newline="") as out:
            return export_steps_csv(contents, out)
    channel = contents.metadata.get("beamrig", {}).get("bus") or "can0"
    messages = frame_messages(contents, channel)
    writer_cls = {"candump": can.CanutilsLogWriter, "asc": can.ASCWriter}[fmt]
    writer = writer_cls(path) if fmt == "asc" else writer_cls(path, channel=channel)
    with writer:
        for msg in messages:
            writer.on_message_received(msg)
    return len(messages)
