"""Rewrite a beamrig log record by record, editing its copies of the config (tests only)."""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from pathlib import Path

from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.writer import Writer

from beamrig.log.metadata import flatten
from beamrig.log.reader import RecordScan, read_log

COPIES = ("message", "attachment", "metadata")


def tampered(src: Path, dst: Path, edit: Callable[[dict], None],
             copies: tuple[str, ...] = COPIES) -> Path:
    """Copy ``src`` to ``dst`` with ``edit`` applied to the chosen copies of its config:
    the ``/config`` message, the ``config.json`` attachment, the ``config`` metadata."""
    edited = copy.deepcopy(read_log(src).config)
    edit(edited)
    as_json = json.dumps(edited).encode()
    scan = RecordScan(src)
    records = iter(scan)
    header = next(records)
    topics: dict[int, str] = {}
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    with open(dst, "wb") as f:
        writer = Writer(f)
        writer.start(profile=header.profile, library=header.library)
        for record in records:
            if isinstance(record, Schema) and record.id not in schema_ids:
                schema_ids[record.id] = writer.register_schema(record.name, record.encoding,
                                                               record.data)
            elif isinstance(record, Channel) and record.id not in channel_ids:
                topics[record.id] = record.topic
                channel_ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schema_ids[record.schema_id])
            elif isinstance(record, Message):
                config = topics[record.channel_id] == "/config" and "message" in copies
                writer.add_message(channel_ids[record.channel_id], record.log_time,
                                   as_json if config else record.data, record.publish_time)
            elif isinstance(record, Attachment):
                writer.add_attachment(record.create_time, record.log_time, record.name,
                                      record.media_type,
                                      as_json if "attachment" in copies else record.data)
            elif isinstance(record, Metadata):
                config = record.name == "config" and "metadata" in copies
                writer.add_metadata(record.name, flatten(edited) if config else dict(record.metadata))
        writer.finish()
    return dst
