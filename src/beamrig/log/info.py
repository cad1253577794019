"""A JSON-able summary of a log: what ``beamrig log info`` shows."""

from __future__ import annotations

from typing import Any

from .environment import HOST_KEYS
from .reader import LogContents, read_log

#: Event levels that count as faults.
FAULT_LEVELS = ("error", "fatal")


def summarize(contents: LogContents) -> dict[str, Any]:
    """Channels, message counts, duration, events and faults, close state, drops."""
    span = contents.time_range_ns
    beamrig_meta = contents.metadata.get("beamrig", {})
    return {
        "path": str(contents.path),
        "clean": contents.clean,
        "stopped_because": contents.stopped_because,
        "close_reason": contents.close_reason,
        "recovered_from": contents.metadata.get("beamrig.recovery", {}).get("source"),
        "library": contents.library,
        "start_time": beamrig_meta.get("start_time"),
        "duration_s": contents.duration_s,
        "start_ns": None if span is None else span[0],
        "end_ns": None if span is None else span[1],
        "steps": len(contents.steps),
        "dropped_messages": contents.dropped,
        #: only a close record has the final count; a log whose writer stopped early
        #: (killed, a full disk) has at most the last once-a-second report
        "dropped_known": contents.close_reason is not None,
        "channels": [{"topic": topic, "schema": schema, "encoding": encoding,
                      "messages": contents.counts.get(topic, 0)}
                     for topic, (schema, encoding) in contents.channels.items()],
        "events": [{"t_s": (e.log_time_ns - span[0]) / 1e9 if span else 0.0,
                    "level": e.level, "name": e.name, "message": e.message}
                   for e in contents.events],
        "faults": sum(e.level in FAULT_LEVELS for e in contents.events),
        "versions": {k.removeprefix("version."): v for k, v in beamrig_meta.items()
                     if k.startswith("version.")},
        "environment": {k: beamrig_meta[k] for k in HOST_KEYS if k in beamrig_meta},
        "realtime": realtime_granted(contents),
        "git_revision": beamrig_meta.get("git_revision"),
        "host": beamrig_meta.get("host"),
        "attachments": sorted(contents.attachments),
    }


def realtime_granted(contents: LogContents) -> list[str]:
    """The real-time settings the run asked for and what it got (its ``REALTIME`` event:
    ``SCHED_FIFO 80: set``, ``mlockall: refused (…)``, …); [] if it logged none."""
    for e in contents.events:
        if e.name == "REALTIME":
            return [part.strip() for part in e.message.split(";") if part.strip()]
    return []


def log_info(path: str) -> dict[str, Any]:
    return summarize(read_log(path))
