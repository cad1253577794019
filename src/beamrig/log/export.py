"""Export a log's signals (CSV of ``/step``), raw frames (candump, Vector ASC) or its
channels for array tools (MATLAB ``.mat``, Parquet: :mod:`.export_arrays`).

Frames are exported in log-time order and stamped with that same clock (the wall
clock of the host that logged them, at the moment the loop handled them), so the
timestamps never run backwards; the drivers' own receive stamps, on another clock
and only for received frames, stay in the log.  The run's start time
(``beamrig.start_time_ns`` metadata) is the ASC ``date``.
"""

from __future__ import annotations

import csv
import datetime
import io
import re
from pathlib import Path
from typing import TextIO

import can

from ..errors import LogFormatError
from .output import atomic_output
from .reader import LogContents

SUFFIX = {"csv": ".csv", "candump": ".log", "asc": ".asc", "mat": ".mat", "parquet": ".parquet"}
FORMATS = tuple(SUFFIX)
DEFAULT_INTERFACE = "can0"
#: Linux network interface names: at most IFNAMSIZ − 1 bytes, no whitespace, '/' or ':'.
IFNAMSIZ = 16
_IFNAME = re.compile(r"[^\s/:]{1,15}")


def check_interface(name: str) -> str:
    """``name`` if it is a valid Linux interface name (for candump lines), else ValueError."""
    if not _IFNAME.fullmatch(name) or name in (".", "..") or len(name.encode()) >= IFNAMSIZ:
        raise ValueError(f"{name!r} is not an interface name (1-{IFNAMSIZ - 1} characters, "
                         "no whitespace, '/' or ':')")
    return name


def export_steps_csv(contents: LogContents, out: TextIO) -> int:
    """One row per ``/step`` record: ``log_time_ns`` and every Step field; returns rows."""
    steps = contents.steps
    names = steps.fields
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(("log_time_ns", *names))
    columns = [steps.log_time_ns.tolist()] + [steps.data[n].astype(
        int if steps.data[n].dtype == bool else steps.data[n].dtype).tolist() for n in names]
    writer.writerows(zip(*columns))
    return len(steps)


def frame_messages(contents: LogContents, channel: str | int | None = None) -> list[can.Message]:
    """``/can/rx`` and ``/can/tx`` merged in log-time order as ``can.Message``.

    ``timestamp`` is the log time (s since the epoch): sorted and stamped by one
    clock.  At equal log times received frames come first; ``is_rx`` tells the
    direction.
    """
    rows = []
    for direction, series in contents.frames.items():
        for t, f in zip(series.log_time_ns.tolist(), series.data):
            dlc = min(int(f["dlc"]), 8)
            rows.append((t, can.Message(
                timestamp=t / 1e9, arbitration_id=int(f["id"]),
                is_extended_id=bool(f["is_extended"]), is_remote_frame=bool(f["is_rtr"]),
                is_error_frame=bool(f["is_error"]), dlc=dlc, data=bytes(f["data"][:dlc]),
                is_rx=direction == "rx", channel=channel)))
    rows.sort(key=lambda row: row[0])  # stable: rx before tx at equal times
    return [msg for _, msg in rows]


def start_time_s(contents: LogContents) -> float:
    """The run's start (s since the epoch): the ``beamrig`` metadata, else the first record."""
    raw = contents.metadata.get("beamrig", {}).get("start_time_ns")
    if raw is not None:
        try:
            return int(raw) / 1e9
        except ValueError:
            pass
    span = contents.time_range_ns
    return 0.0 if span is None else span[0] / 1e9


def _csv(contents: LogContents, tmp: Path, channel: int, interface: str) -> int:
    with open(tmp, "w", newline="") as out:
        return export_steps_csv(contents, out)


def _candump(contents: LogContents, tmp: Path, channel: int, interface: str) -> int:
    messages = frame_messages(contents, interface)
    with can.CanutilsLogWriter(tmp, channel=interface) as writer:
        for msg in messages:
            writer.on_message_received(msg)
    return len(messages)


def _asc(contents: LogContents, tmp: Path, channel: int, interface: str) -> int:
    messages = frame_messages(contents)  # no channel of their own: the writer's
    text = io.StringIO()
    writer = can.ASCWriter(text, channel=channel)
    for msg in messages:
        writer.on_message_received(msg)
    body = text.getvalue()  # not writer.stop(): it would close the text before we read it
    # the header's date is the run's start, not the time of the export
    start = writer._format_header_datetime(datetime.datetime.fromtimestamp(start_time_s(contents)))
    first, _, rest = body.partition("\n")
    if not first.startswith("date "):
        raise LogFormatError("python-can's ASC writer changed its header")  # pragma: no cover
    with open(tmp, "w") as out:
        out.write(f"date {start}\n{rest}")
        out.write("End TriggerBlock\n")
    return len(messages)


def _mat(contents: LogContents, tmp: Path, channel: int, interface: str) -> int:
    from .export_arrays import write_mat

    return write_mat(contents, tmp)


def _parquet(contents: LogContents, tmp: Path, channel: int, interface: str) -> int:
    from .export_arrays import write_parquet

    return write_parquet(contents, tmp)


#: Format → writer of the temporary output (``contents, tmp, channel, interface`` → count).
EXPORTERS = {"csv": _csv, "candump": _candump, "asc": _asc, "mat": _mat, "parquet": _parquet}


def export(contents: LogContents, fmt: str, path: str | Path, *, channel: int = 1,
           interface: str = DEFAULT_INTERFACE, overwrite: bool = False) -> int:
    """Write ``contents`` to ``path`` as ``fmt``; returns the number of rows or frames
    (``mat``: records of every channel; ``parquet``: ``/step`` rows).

    ``channel`` is the ASC channel number (≥ 1), ``interface`` the candump interface
    name.  The file appears complete or not at all; it is never the log itself
    (same path or a hard link), and an existing file is refused unless ``overwrite``.
    """
    if fmt not in EXPORTERS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, not {fmt!r}")
    if channel < 1:
        raise ValueError(f"ASC channel numbers start at 1, not {channel}")
    check_interface(interface)
    with atomic_output(path, inputs=[contents.path], overwrite=overwrite) as tmp:
        return EXPORTERS[fmt](contents, tmp, channel, interface)
