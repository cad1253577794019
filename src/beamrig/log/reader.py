"""Read beamrig logs, complete or truncated, and rewrite truncated ones (``recover``).

A log whose writer was killed has no summary or index, so ``mcap.reader.make_reader``
yields nothing.  Everything here therefore reads the file front to back with
``mcap``'s :class:`~mcap.stream_reader.StreamReader` (what ``NonSeekingReader`` uses)
and stops at the first record that is incomplete or corrupt, keeping every complete
one before it.  A file is *clean* when the reader reached the footer.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.exceptions import InvalidMagic, RecordLengthLimitExceeded
from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from ..errors import LogFormatError
from .event import Event
from .schema import (CDR_HEADER, DROPPED_EVENT, FRAME_DTYPE, FRAME_STRUCT, LEVEL_NAMES,
                     STEP_DTYPE, STEP_SCHEMA_NAME, fields_from_msgdef, parse_dropped, record_dtype,
                     unpack_shape)

_MAGIC = b"\x89MCAP0\r\n"
_MAX_LOG_TIME = 2**63 - 1  #: log times are int64 ns since the epoch
_LIBRARY_PREFIX = "beamrig"


@dataclass(frozen=True)
class Series:
    """Messages of one topic: log times and the decoded payloads, one row each."""

    log_time_ns: np.ndarray  #: int64, ns since the Unix epoch
    data: np.ndarray  #: structured array (steps, frames) or 2-D float64 (shapes)

    def __len__(self) -> int:
        return len(self.log_time_ns)

    @property
    def fields(self) -> tuple[str, ...]:
        """The record's field names (steps, frames: the reader builds a structured array)."""
        names = self.data.dtype.names
        if names is None:
            raise LogFormatError("these records have no fields (a 2-D array, not a record series)")
        return names


@dataclass
class LogContents:
    """Everything in a beamrig log, decoded."""

    path: Path
    clean: bool  #: the footer was reached: the writer finished the file
    stopped_because: str | None  #: why reading stopped early (truncated / corrupt), else None
    library: str
    config: dict[str, Any] | None
    metadata: dict[str, dict[str, str]]
    attachments: dict[str, bytes]
    steps: Series  #: ``/step`` rows with the fields of the file's Step schema
    frames: dict[str, Series]  #: ``"rx"`` / ``"tx"`` → ``/can/rx`` / ``/can/tx`` frames
    shapes: Series  #: ``/observer/shape``: ``data[k]`` is ŵ at ``shape_x``
    shape_x: np.ndarray | None
    events: list[Event]
    counts: dict[str, int]  #: messages per topic (every channel, also unknown ones)
    channels: dict[str, tuple[str, str]] = field(default_factory=dict)  #: topic → (schema, encoding)

    @property
    def close_reason(self) -> str | None:
        """Why the writer process ended the log ("closed", …), None if it never did."""
        return self.metadata.get("beamrig.close", {}).get("reason")

    @property
    def dropped(self) -> int:
        """Messages the loop dropped because the hand-off was full (0 if none reported)."""
        final = self.metadata.get("beamrig.close", {}).get("dropped_messages")
        if final is not None:
            return int(final)
        counts = [parse_dropped(e.message) for e in self.events if e.name == DROPPED_EVENT]
        return max((c for c in counts if c is not None), default=0)

    @property
    def time_range_ns(self) -> tuple[int, int] | None:
        times = [s.log_time_ns for s in (self.steps, self.shapes, *self.frames.values()) if len(s)]
        times += [np.array([e.log_time_ns for e in self.events], dtype=np.int64)] if self.events else []
        if not times:
            return None
        return int(min(t.min() for t in times)), int(max(t.max() for t in times))

    @property
    def duration_s(self) -> float:
        span = self.time_range_ns
        return 0.0 if span is None else (span[1] - span[0]) / 1e9


class RecordScan:
    """Iterate the MCAP records of ``path`` front to back, tolerating a damaged tail.

    After iteration, :attr:`clean` says whether the footer was reached and
    :attr:`stopped_because` why not.  A file that is not a beamrig MCAP log raises
    :class:`~beamrig.errors.LogFormatError` naming it.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.clean = False
        self.stopped_because: str | None = None
        self.library = ""

    def __iter__(self) -> Iterator[Any]:
        size = os.path.getsize(self.path)
        with open(self.path, "rb") as f:
            head = f.read(len(_MAGIC))
            if not head:
                raise LogFormatError(f"{self.path}: empty file, not an MCAP log")
            if head != _MAGIC:
                raise LogFormatError(f"{self.path}: not an MCAP file (starts with {head!r})")
            f.seek(0)
            records = StreamReader(f, validate_crcs=True, record_size_limit=size).records
            try:
                header = next(records)
            except Exception as exc:  # noqa: BLE001 - anything the parser raises on garbage
                raise LogFormatError(f"{self.path}: MCAP header unreadable ({_describe(exc)})") from exc
            if not isinstance(header, Header) or not header.library.startswith(_LIBRARY_PREFIX):
                library = getattr(header, "library", "?")
                raise LogFormatError(f"{self.path}: an MCAP file but not a beamrig log "
                                     f"(written by {library!r})")
            self.library = header.library
            yield header
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    self.clean = True
                    return
                except Exception as exc:  # noqa: BLE001 - the parser's many ways to meet a damaged tail
                    self.stopped_because = _describe(exc)
                    return
                yield record


def _describe(exc: BaseException) -> str:
    if isinstance(exc, InvalidMagic):
        return "bad magic after the footer"
    if isinstance(exc, RecordLengthLimitExceeded):  # the limit is the file size
        return "truncated (the last record extends past the end of the file)"
    kind = "truncated" if type(exc).__name__ in ("EndOfFile", "error") else "corrupt"
    return f"{kind} ({type(exc).__name__}: {exc})" if str(exc) else f"{kind} ({type(exc).__name__})"


def read_log(path: str | Path) -> LogContents:
    """Read and decode a beamrig log, complete or truncated.

    Raises
    ------
    LogFormatError
        ``path`` is empty, not MCAP, not a beamrig log, or holds records that
        contradict their schema.
    """
    scan = RecordScan(path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    payloads: dict[int, tuple[list[int], list[bytes]]] = {}
    metadata: dict[str, dict[str, str]] = {}
    attachments: dict[str, bytes] = {}
    for record in scan:
        if isinstance(record, Message):
            if record.log_time > _MAX_LOG_TIME:
                raise LogFormatError(f"{scan.path}: corrupt message: log time {record.log_time} ns "
                                     f"is past the year 2262 (beyond int64)")
            times, datas = payloads.setdefault(record.channel_id, ([], []))
            times.append(record.log_time)
            datas.append(record.data)
        elif isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Metadata):
            metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Attachment):
            attachments[record.name] = record.data
    _check_metadata(scan.path, metadata)
    by_topic = {channels[cid].topic: (channels[cid], payloads.get(cid, ([], [])))
                for cid in channels}
    decode = _Decoder(scan.path, schemas)
    return LogContents(
        path=scan.path, clean=scan.clean, stopped_because=scan.stopped_because,
        library=scan.library,
        config=decode.config(by_topic.get("/config")),
        metadata=metadata, attachments=attachments,
        steps=decode.steps(by_topic.get("/step")),
        frames={d: decode.frames(by_topic.get(f"/can/{d}")) for d in ("rx", "tx")},
        shapes=(shapes := decode.shapes(by_topic.get("/observer/shape")))[0],
        shape_x=shapes[1],
        events=decode.events(by_topic.get("/events")),
        counts={topic: len(p[0]) for topic, (_, p) in by_topic.items()},
        channels={ch.topic: (schemas[ch.schema_id].name if ch.schema_id in schemas else "",
                             ch.message_encoding) for ch in channels.values()},
    )


#: Metadata values that are counts or times in ns: each a non-negative integer.
_COUNT_KEYS = {"beamrig": ("start_time_ns",),
               "beamrig.close": ("dropped_messages", "messages", "end_time_ns"),
               "beamrig.recovery": ("messages",)}


def _check_metadata(path: Path, metadata: dict[str, dict[str, str]]) -> None:
    """Refuse metadata whose counts are not counts (a damaged or edited close record)."""
    for name, keys in _COUNT_KEYS.items():
        for key in keys:
            value = metadata.get(name, {}).get(key)
            if value is not None and not (value.isascii() and value.isdigit()):
                shown = value if len(value) <= 40 else value[:39] + "…"
                raise LogFormatError(f"{path}: corrupt metadata: {name}.{key} must be a "
                                     f"non-negative integer, not {shown!r}")


_Entry = tuple[Channel, tuple[list[int], list[bytes]]] | None


class _Decoder:
    """Payloads of one topic → arrays, checking them against the layouts we write."""

    def __init__(self, path: Path, schemas: dict[int, Schema]) -> None:
        self.path = path
        self.schemas = schemas

    def _fixed(self, entry: _Entry, dtype: np.dtype, what: str) -> Series:
        if entry is None or not entry[1][0]:
            return Series(np.zeros(0, np.int64), np.zeros(0, dtype))
        times, datas = entry[1]
        bad = next((d for d in datas if len(d) != dtype.itemsize or d[:4] != CDR_HEADER), None)
        if bad is not None:
            raise LogFormatError(f"{self.path}: a {what} record of {len(bad)} bytes does not "
                                 f"match its schema ({dtype.itemsize} bytes, CDR little endian)")
        return Series(np.array(times, np.int64), np.frombuffer(b"".join(datas), dtype))

    def steps(self, entry: _Entry) -> Series:
        schema = self.schemas.get(entry[0].schema_id) if entry else None
        if schema is None or schema.name != STEP_SCHEMA_NAME:
            return self._fixed(None, STEP_DTYPE, "Step")
        try:  # the file's own layout
            dtype = record_dtype(fields_from_msgdef(schema.data.decode("utf-8")))
        except (ValueError, LogFormatError) as exc:  # not UTF-8, not a flat msg, repeated names
            raise LogFormatError(f"{self.path}: corrupt {STEP_SCHEMA_NAME} schema "
                                 f"({type(exc).__name__}: {str(exc)[:80]})") from exc
        return self._fixed(entry, dtype, "Step")

    def frames(self, entry: _Entry) -> Series:
        assert FRAME_STRUCT.size == FRAME_DTYPE.itemsize
        return self._fixed(entry, FRAME_DTYPE, "CAN frame")

    def shapes(self, entry: _Entry) -> tuple[Series, np.ndarray | None]:
        if entry is None or not entry[1][0]:
            return Series(np.zeros(0, np.int64), np.zeros((0, 0))), None
        times, datas = entry[1]
        try:
            decoded = [unpack_shape(d) for d in datas]
        except ValueError as exc:
            raise LogFormatError(f"{self.path}: malformed /observer/shape record ({exc})") from exc
        x = decoded[0][1]
        if any(w.size != x.size for w, _ in decoded):
            raise LogFormatError(f"{self.path}: /observer/shape changes its node count")
        return Series(np.array(times, np.int64), np.stack([w for w, _ in decoded])), x.copy()

    def _json(self, entry: _Entry) -> Iterator[tuple[int, Any]]:
        if entry is None:
            return
        for t, data in zip(*entry[1]):
            try:
                yield t, json.loads(data)
            except ValueError as exc:
                raise LogFormatError(f"{self.path}: {entry[0].topic}: bad JSON ({exc})") from exc

    def events(self, entry: _Entry) -> list[Event]:
        try:
            return [Event(t, LEVEL_NAMES.get(m["level"], str(m["level"])), m["name"], m["message"])
                    for t, m in self._json(entry)]
        except (KeyError, TypeError) as exc:
            raise LogFormatError(f"{self.path}: /events message is not a foxglove.Log ({exc})") from exc

    def config(self, entry: _Entry) -> dict[str, Any] | None:
        return next((m for _, m in self._json(entry)), None)


def recover(src: str | Path, dst: str | Path, *, overwrite: bool = False) -> LogContents:
    """Rewrite the complete records of ``src`` (typically truncated) into an indexed ``dst``.

    Returns the contents of ``dst`` as read back.  ``dst`` gets a
    ``beamrig.recovery`` metadata record: source, whether it was clean, where it stopped.
    ``dst`` appears complete or not at all (written under a temporary name, then
    moved); it is never ``src`` itself (same path, hard link or symlink: refused
    before anything is written), and an existing ``dst`` is refused unless ``overwrite``.
    """
    from mcap.writer import Writer

    from .output import atomic_output

    src, dst = Path(src), Path(dst)
    scan = RecordScan(src)
    with atomic_output(dst, inputs=[src], overwrite=overwrite) as tmp:
        records = iter(scan)
        header = next(records)
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        with open(tmp, "wb") as f:
            writer = Writer(f)
            writer.start(profile=header.profile, library=header.library)
            messages = 0
            for record in records:
                if isinstance(record, Schema) and record.id not in schema_ids:
                    schema_ids[record.id] = writer.register_schema(record.name, record.encoding,
                                                                   record.data)
                elif isinstance(record, Channel) and record.id not in channel_ids:
                    channel_ids[record.id] = writer.register_channel(
                        record.topic, record.message_encoding,
                        schema_ids.get(record.schema_id, 0), dict(record.metadata))
                elif isinstance(record, Message) and record.channel_id in channel_ids:
                    writer.add_message(channel_ids[record.channel_id], record.log_time,
                                       record.data, record.publish_time, record.sequence)
                    messages += 1
                elif isinstance(record, Attachment):
                    writer.add_attachment(record.create_time, record.log_time, record.name,
                                          record.media_type, record.data)
                elif isinstance(record, Metadata) and record.name != "beamrig.recovery":
                    writer.add_metadata(record.name, dict(record.metadata))
            writer.add_metadata("beamrig.recovery", {
                "source": str(src), "source_clean": str(scan.clean),
                "stopped_because": scan.stopped_because or "", "messages": str(messages)})
            writer.finish()  # type: ignore[no-untyped-call]  # mcap's Writer is unannotated
        try:  # a recovered file must read back, or it is not written
            contents = read_log(tmp)
        except LogFormatError as exc:  # what is wrong came from the source: name it
            raise LogFormatError(str(exc).replace(str(tmp), str(src))) from exc
    return dataclasses.replace(contents, path=dst)
