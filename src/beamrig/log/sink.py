"""The MCAP side of a log: file head, framed batches of records, close record.

Both log producers end here: the live writer process (:mod:`beamrig.log.writer`)
hands it the batches it copies out of the shared-memory ring, and the offline run
log (:mod:`beamrig.offline.log`) the batches it frames itself, in-process.  So every
log has the same head (schemas, channels, ``/config`` as the first message, the
``config.json`` attachment, ``beamrig`` and ``config`` metadata) and the same
``beamrig.close`` record.

Batch framing: each record is ``<QIH`` = log time [ns], payload length, topic id
(index in :data:`~beamrig.log.schema.TOPICS`), followed by the payload.
"""

from __future__ import annotations

import json
import struct
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol

from .metadata import flatten, run_metadata
from .output import open_new
from .schema import DROPPED_EVENT, LOG_LEVELS, TOPIC_ID, TOPICS, dropped_message, encode_log

#: Record header inside a batch: log time ns, payload length, topic id.
RECORD_HEADER = struct.Struct("<QIH")
_TOPIC_EVENTS = TOPIC_ID["/events"]


@dataclass(frozen=True)
class SinkSetup:
    """What a :class:`McapSink` needs to start a file (picklable: it crosses ``spawn``)."""

    path: str
    config_json: str  #: the run's config as JSON, written three times in the head
    start_time_ns: int  #: wall clock of the run's start: log time of ``/config``
    metadata: Mapping[str, str] = field(default_factory=dict)  #: extra ``beamrig`` metadata
    compression: str = "zstd"  #: chunk compression: ``zstd``, ``lz4`` or ``none``
    overwrite: bool = False  #: replace an existing file (else it is refused)


class LogSink(Protocol):
    """What the writer process drives: a :class:`McapSink`, or one with a live view
    beside it (:class:`~beamrig.log.live_view.LiveTee`)."""

    @property
    def closing(self) -> dict[str, dict[str, str]]:
        """Metadata records written at the close (the run's, added before :meth:`finish`)."""

    def write_batch(self, batch: bytes) -> None: ...
    def flush(self) -> None: ...
    def note_dropped(self, dropped: int, force: bool = False) -> None: ...
    def finish(self, reason: str) -> None: ...
    def abandon(self) -> None: ...


class McapSink:
    """Framed batches → ``mcap.Writer``; the file's head is on disk when this returns.

    Raises :class:`~beamrig.errors.OutputExistsError` if the file exists and
    ``setup.overwrite`` is false.
    """

    def __init__(self, setup: SinkSetup) -> None:
        # mcap's Writer: flush() and finish() carry no annotations (hence their type: ignore)
        from mcap.writer import CompressionType, Writer

        from .. import __version__

        self.setup = setup
        self.closing: dict[str, dict[str, str]] = {}  #: metadata records written at the close
        self.file = open_new(setup.path, setup.overwrite)
        try:
            self.writer = Writer(self.file, chunk_size=4 << 20,
                                 compression=CompressionType[setup.compression.upper()])
            self.writer.start(profile="", library=f"beamrig {__version__}")
            self.channels = []
            for topic in TOPICS:
                schema_id = self.writer.register_schema(topic.schema_name, topic.schema_encoding,
                                                        topic.schema.encode())
                self.channels.append(self.writer.register_channel(
                    topic.topic, topic.message_encoding, schema_id))
            t0 = setup.start_time_ns
            config_bytes = setup.config_json.encode()
            self.writer.add_message(self.channels[TOPIC_ID["/config"]], t0, config_bytes, t0)
            self.writer.flush()  # type: ignore[no-untyped-call]  # first chunk: schemas, channels, /config
            self.writer.add_attachment(t0, t0, "config.json", "application/json", config_bytes)
            self.writer.add_metadata("beamrig", run_metadata(t0, setup.metadata))
            self.writer.add_metadata("config", flatten(json.loads(setup.config_json)))
            self.writer.flush()  # type: ignore[no-untyped-call]  # all of it on disk before the first cycle
        except BaseException:
            self.file.close()
            raise
        self.messages = 0
        self.dropped = 0
        self.dropped_reported = 0
        self.last_report_ns = 0

    def write_batch(self, batch: bytes) -> None:
        """Add every framed record of ``batch`` (see the module docstring) to the file."""
        add, channels = self.writer.add_message, self.channels
        pos, header, n = 0, RECORD_HEADER.size, len(batch)
        while pos < n:
            log_time, length, topic = RECORD_HEADER.unpack_from(batch, pos)
            pos += header
            add(channels[topic], log_time, batch[pos:pos + length], log_time)
            pos += length
            self.messages += 1

    def flush(self) -> None:
        self.writer.flush()  # type: ignore[no-untyped-call]  # see __init__

    def note_dropped(self, dropped: int, force: bool = False) -> None:
        """Log the drop count as an event, at most once a second (and at the end)."""
        self.dropped = dropped
        now = time.time_ns()
        if dropped > self.dropped_reported and (force or now - self.last_report_ns >= 1e9):
            self.writer.add_message(self.channels[_TOPIC_EVENTS], now,
                                    encode_log(now, LOG_LEVELS["warning"], DROPPED_EVENT,
                                               dropped_message(dropped)), now)
            self.dropped_reported, self.last_report_ns = dropped, now

    def event(self, level: str, name: str, message: str) -> None:
        """An ``/events`` entry written by the writer process itself (the live view's
        operator decisions), stamped now."""
        now = time.time_ns()
        self.writer.add_message(self.channels[_TOPIC_EVENTS], now,
                                encode_log(now, LOG_LEVELS[level], name, message), now)

    def finish(self, reason: str) -> None:
        """Write the ``beamrig.close`` record (why the log ended, counts) and the footer."""
        self.note_dropped(self.dropped, force=True)
        self.writer.flush()  # type: ignore[no-untyped-call]  # the last chunk goes before the close record, not after it
        end = time.time_ns()
        for name, values in self.closing.items():  # what the run learnt (e.g. beamrig.reference)
            self.writer.add_metadata(name, values)
        self.writer.add_metadata("beamrig.close", {
            "reason": reason, "dropped_messages": str(self.dropped),
            "messages": str(self.messages), "end_time_ns": str(end)})
        self.writer.finish()  # type: ignore[no-untyped-call]  # see __init__
        self.file.close()

    def abandon(self) -> None:
        """Close the file without a footer (what a crash leaves: ``log recover`` reads it)."""
        self.file.close()
