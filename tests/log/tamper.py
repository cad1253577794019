"""Rewrite a beamrig log record by record, editing what a tamperer (or bad luck) would:
its copies of the config, metadata values, schema texts (tests only)."""

from __future__ import annotations

import copy
import json
from collections.abc import Callable, Mapping
from pathlib import Path

from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.writer import Writer

from beamrig.log.metadata import flatten
from beamrig.log.reader import RecordScan, read_log

COPIES = ("message", "attachment", "metadata")


def rewritten(src: Path, dst: Path, *, chunked: bool = True,
              metadata: Mapping[str, Mapping[str, str]] | None = None,
              schemas: Mapping[str, bytes] | None = None) -> Path:
    """Copy ``src`` to ``dst``, updating metadata records (name → key → value) and replacing
    schema texts (schema name → bytes); ``chunked=False`` writes every record bare (no
    chunk CRC: damage reaches the decoders)."""
    return _copy(src, dst, chunked=chunked, metadata=metadata or {}, schemas=schemas or {})


def tampered(src: Path, dst: Path, edit: Callable[[dict], None],
             copies: tuple[str, ...] = COPIES) -> Path:
    """Copy ``src`` to ``dst`` with ``edit`` applied to the chosen copies of its config:
    the ``/config`` message, the ``config.json`` attachment, the ``config`` metadata."""
    edited = copy.deepcopy(read_log(src).config)
    edit(edited)
    return _copy(src, dst, config=(json.dumps(edited).encode(), flatten(edited), copies))


def _copy(src: Path, dst: Path, *, chunked: bool = True, metadata=None, schemas=None,
          config=None) -> Path:
    metadata, schemas = metadata or {}, schemas or {}
    as_json, flat, copies = config or (b"", {}, ())
    records = iter(RecordScan(src))
    header = next(records)
    topics: dict[int, str] = {}
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    with open(dst, "wb") as f:
        writer = Writer(f, use_chunking=chunked)
        writer.start(profile=header.profile, library=header.library)
        for record in records:
            if isinstance(record, Schema) and record.id not in schema_ids:
                schema_ids[record.id] = writer.register_schema(
                    record.name, record.encoding, schemas.get(record.name, record.data))
            elif isinstance(record, Channel) and record.id not in channel_ids:
                topics[record.id] = record.topic
                channel_ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schema_ids[record.schema_id])
            elif isinstance(record, Message):
                edit = topics[record.channel_id] == "/config" and "message" in copies
                writer.add_message(channel_ids[record.channel_id], record.log_time,
                                   as_json if edit else record.data, record.publish_time)
            elif isinstance(record, Attachment):
                writer.add_attachment(record.create_time, record.log_time, record.name,
                                      record.media_type,
                                      as_json if "attachment" in copies else record.data)
            elif isinstance(record, Metadata):
                values = dict(record.metadata)
                if record.name == "config" and "metadata" in copies:
                    values = flat
                values.update(metadata.get(record.name, {}))
                writer.add_metadata(record.name, values)
        writer.finish()
    return dst
