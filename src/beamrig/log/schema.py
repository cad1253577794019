"""The log's topics, their schemas and hand-packed CDR encoders.

Every numeric stream is a ROS 2 message (``ros2msg`` schema text, ``cdr``
encoding) so Foxglove decodes it; rare messages are JSON with a ``jsonschema``.
CDR (XCDR1, little endian) is a 4-byte encapsulation header ``00 01 00 00``
followed by the fields in order, each primitive aligned to its own size
relative to the first byte after that header; fixed arrays have no length,
sequences and strings a ``uint32`` count first.  Because every field of our
records has a fixed size, each record packs with one precompiled
:class:`struct.Struct` (≈ 0.5 µs) instead of a generic serializer.

``STEP_FIELDS`` is the one list of the per-cycle record: the packer, the
``ros2msg`` text and the reader's NumPy dtype are all derived from it.
"""

from __future__ import annotations

import json
import re
import struct
from importlib import resources
from typing import NamedTuple

import numpy as np

from ..errors import LogFormatError
from .event import EventName

#: CDR encapsulation: representation id CDR_LE (0x0001), options 0.
CDR_HEADER = b"\x00\x01\x00\x00"


class Field(NamedTuple):
    """One field of a fixed-size ROS 2 message."""

    name: str
    ros_type: str  #: a ROS 2 primitive: float64, float32, uint64, uint32, uint8, bool
    unit: str
    doc: str


# (struct code, size == alignment) for the primitives we use.
_PRIMITIVES = {
    "bool": "?", "uint8": "B", "int8": "b", "uint16": "H", "int16": "h",
    "uint32": "I", "int32": "i", "float32": "f", "uint64": "Q", "int64": "q", "float64": "d",
}

#: The per-cycle record ``beamrig_msgs/msg/Step``: everything an offline replay needs.
#: Adding a field is one line here, one in :class:`StepRecord` and one argument at the call site.
STEP_FIELDS: tuple[Field, ...] = (
    Field("cycle", "uint64", "", "cycle index since start; a gap is a skipped cycle"),
    Field("t", "float64", "s", "cycle deadline, monotonic seconds since the loop started"),
    Field("w0_m", "float64", "m", "tip displacement w(0) as decoded, SI"),
    Field("phi0_rad", "float64", "rad", "tip rotation φ(0) as decoded, SI"),
    Field("base_w_m", "float64", "m", "base position W = w(1) from the encoder, SI"),
    Field("wt0_mps", "float64", "m/s", "measured tip velocity w_t(0) as decoded, SI (NaN: not measured)"),
    Field("w0", "float64", "model", "tip displacement w(0), model units"),
    Field("phi0", "float64", "model", "tip rotation φ(0), model units"),
    Field("base_w", "float64", "model", "base position W, model units"),
    Field("tip_velocity", "float64", "model", "tip velocity w_t(0) the observer used"),
    Field("tip_status", "uint8", "", "0: this cycle's tip-sensor frame arrived usable; "
                                     "1: none in time (the newest known value is held)"),
    Field("encoder_status", "uint8", "", "0: this cycle's encoder frame arrived usable; "
                                         "1: none in time (the newest known value is held)"),
    Field("drive_status", "uint8", "", "last drive state code reported by the drive"),
    Field("phase", "uint8", "", "controller phase: 0 arming, 1 running (law active), 2 stopping"),
    Field("u", "float64", "model", "force command U sent, model units"),
    Field("u_n", "float64", "N", "force command U sent, newtons"),
    Field("saturated", "bool", "", "U was clipped at the force limit"),
    Field("slew_limited", "bool", "", "U was limited by the slew-rate limit"),
    Field("w_hat_1", "float64", "model", "observer ŵ(1)"),
    Field("w_hat_t_1", "float64", "model", "observer ŵ_t(1)"),
    Field("v_hat", "float64", "model", "observer storage function V̂"),
    Field("lateness_us", "float32", "µs", "wake-up lateness past the cycle deadline"),
    Field("latency_us", "float32", "µs", "sensor frame received → command sent"),
    Field("compute_us", "float32", "µs", "observer + control computation time"),
    Field("frames_ok", "uint32", "", "valid frames received since start"),
    Field("frames_lost", "uint32", "", "expected frames missing since start"),
    Field("frames_bad", "uint32", "", "frames rejected (CRC, counter, length) since start"),
    Field("overrun", "bool", "", "this cycle finished after its period"),
    # appended (older logs lack it: 0); the law and the observer took base_w_m − reference_m
    Field("reference_m", "float64", "m", "position reference W_ref the law, the observer's W and the "
                                         "travel limit act from (rig.reference), SI"),
)
#: Fields a caller may leave out, with the value they then take (appended ones, for older callers).
STEP_DEFAULTS = {"reference_m": 0.0}
STEP_NAMES: tuple[str, ...] = tuple(f.name for f in STEP_FIELDS)


class StepRecord(NamedTuple):
    """One ``/step`` record: ``STEP_FIELDS``' names in order, each with its Python type and
    ``STEP_DEFAULTS``' defaults (tests/log/test_schema.py checks they agree).  Built with
    keywords (they bind to parameters, so no per-cycle dict) and packed positionally
    (``*record``); declared, not generated, so that a type checker sees its fields.
    """

    cycle: int
    t: float
    w0_m: float
    phi0_rad: float
    base_w_m: float
    wt0_mps: float
    w0: float
    phi0: float
    base_w: float
    tip_velocity: float
    tip_status: int
    encoder_status: int
    drive_status: int
    phase: int
    u: float
    u_n: float
    saturated: bool
    slew_limited: bool
    w_hat_1: float
    w_hat_t_1: float
    v_hat: float
    lateness_us: float
    latency_us: float
    compute_us: float
    frames_ok: int
    frames_lost: int
    frames_bad: int
    overrun: bool
    reference_m: float = 0.0


def struct_layout(fields: tuple[Field, ...]) -> tuple[str, list[int]]:
    """struct format (after the CDR header) with CDR alignment padding, and field offsets."""
    fmt, offsets, offset = "<", [], 0
    for f in fields:
        code = _PRIMITIVES[f.ros_type]
        size = struct.calcsize("<" + code)
        pad = -offset % size
        fmt += "x" * pad + code
        offset += pad
        offsets.append(offset)
        offset += size
    return fmt, offsets


def msgdef(fields: tuple[Field, ...]) -> str:
    """The ``ros2msg`` schema text of a flat message."""
    return "".join(f"{f.ros_type} {f.name}\n" for f in fields)


def fields_from_msgdef(text: str) -> tuple[Field, ...]:
    """Parse a flat ``ros2msg`` text back into fields (reads logs written by older versions)."""
    fields = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) != 2 or parts[0] not in _PRIMITIVES:
            raise LogFormatError(f"unsupported Step schema line {line!r}")
        fields.append(Field(parts[1], parts[0], "", ""))
    return tuple(fields)


def record_dtype(fields: tuple[Field, ...]) -> np.dtype:
    """NumPy dtype of a whole CDR payload (header included), for ``np.frombuffer``."""
    fmt, offsets = struct_layout(fields)
    np_types = {"bool": "?", "float64": "<f8", "float32": "<f4", "uint64": "<u8",
                "int64": "<i8", "uint32": "<u4", "int32": "<i4", "uint16": "<u2",
                "int16": "<i2", "uint8": "u1", "int8": "i1"}
    return np.dtype({
        "names": [f.name for f in fields],
        "formats": [np_types[f.ros_type] for f in fields],
        "offsets": [len(CDR_HEADER) + o for o in offsets],
        "itemsize": len(CDR_HEADER) + struct.calcsize(fmt),
    })


STEP_SCHEMA_NAME = "beamrig_msgs/msg/Step"
STEP_MSGDEF = msgdef(STEP_FIELDS)
#: Packs the Step fields (in ``STEP_NAMES`` order) after the CDR header.
STEP_STRUCT = struct.Struct("<4s" + struct_layout(STEP_FIELDS)[0][1:])
STEP_DTYPE = record_dtype(STEP_FIELDS)

# -- can_msgs/msg/Frame ------------------------------------------------------------
FRAME_SCHEMA_NAME = "can_msgs/msg/Frame"
FRAME_MSGDEF = """\
std_msgs/Header header
uint32 id
bool is_rtr
bool is_extended
bool is_error
uint8 dlc
uint8[8] data
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
"""
#: header.stamp (sec, nanosec), frame_id "" (length 1 incl. NUL, 1 byte), 3 pad,
#: id, 3 flags, dlc, data[8] (``8s`` zero-pads short payloads).
FRAME_STRUCT = struct.Struct("<4siII1s3xI???B8s")
FRAME_DTYPE = np.dtype({
    "names": ["sec", "nanosec", "id", "is_rtr", "is_extended", "is_error", "dlc", "data"],
    "formats": ["<i4", "<u4", "<u4", "?", "?", "?", "u1", ("u1", 8)],
    "offsets": [4, 8, 20, 24, 25, 26, 27, 28],
    "itemsize": FRAME_STRUCT.size,
})

# -- beamrig_msgs/msg/Shape ----------------------------------------------------------
SHAPE_SCHEMA_NAME = "beamrig_msgs/msg/Shape"
SHAPE_MSGDEF = "float64[] w_hat\nfloat64[] x\n"


class ShapeLayout:
    """CDR layout of a Shape with ``n`` nodes: two ``float64`` sequences of length n.

    Offsets after the 4-byte header: count at 0, values at 8 (aligned to 8); the
    second count at 8 + 8n, its values at 16 + 8n.  Only ``w_hat`` changes per
    cycle, so the rest is a constant byte string.
    """

    def __init__(self, x: np.ndarray) -> None:
        x = np.ascontiguousarray(x, dtype="<f8")
        n = x.size
        self.n = n
        self.size = 4 + 16 + 16 * n
        self.w_hat_start = 4 + 8  #: byte offset of w_hat's values in the payload
        self.prefix = CDR_HEADER + struct.pack("<I4x", n)
        self.suffix = struct.pack("<I4x", n) + x.tobytes()

    def pack(self, w_hat: np.ndarray) -> bytes:
        return self.prefix + np.ascontiguousarray(w_hat, dtype="<f8").tobytes() + self.suffix


def unpack_shape(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """(w_hat, x) of one Shape payload."""
    n = struct.unpack_from("<I", data, 4)[0]
    w_hat = np.frombuffer(data, "<f8", n, 12)
    x = np.frombuffer(data, "<f8", n, 12 + 8 * n + 8)
    return w_hat, x


# -- JSON topics -------------------------------------------------------------------
#: foxglove.Log levels.
LOG_LEVELS = {"unknown": 0, "debug": 1, "info": 2, "warning": 3, "error": 4, "fatal": 5}
LEVEL_NAMES = {v: k for k, v in LOG_LEVELS.items()}

LOG_SCHEMA_NAME = "foxglove.Log"
LOG_JSONSCHEMA = {
    "title": "foxglove.Log",
    "description": "A log message",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object", "title": "time", "description": "Timestamp of log message",
            "properties": {"sec": {"type": "integer", "minimum": 0},
                           "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
        },
        "level": {"title": "foxglove.LogLevel", "description": "Log level",
                  "oneOf": [{"title": k.upper(), "const": v} for k, v in LOG_LEVELS.items()]},
        "message": {"type": "string", "description": "Log message"},
        "name": {"type": "string", "description": "Process or node name"},
        "file": {"type": "string", "description": "Filename"},
        "line": {"type": "integer", "minimum": 0, "description": "Line number in the file"},
    },
}

CONFIG_SCHEMA_NAME = "beamrig.Config"
#: The config's JSON Schema, generated from the config dataclasses (``beamrig config
#: schema``; ``log/`` does not import the config, so it ships the generated text and a
#: test keeps the two equal).
CONFIG_JSONSCHEMA = json.loads(resources.files(__package__).joinpath("config.schema.json").read_text("utf-8"))


def encode_log(log_time_ns: int, level: int, name: str, message: str) -> bytes:
    """A foxglove.Log JSON payload."""
    return json.dumps({
        "timestamp": {"sec": log_time_ns // 1_000_000_000, "nsec": log_time_ns % 1_000_000_000},
        "level": level, "message": message, "name": name, "file": "", "line": 0,
    }).encode()


# The writer process reports drops as events; the reader recovers the count from them
# when a file has no final metadata (it was killed).
DROPPED_EVENT = EventName.LOG_DROPPED.value
_DROPPED_RE = re.compile(r"^(\d+) messages dropped")


def dropped_message(count: int) -> str:
    return f"{count} messages dropped since start (hand-off to the writer was full)"


def parse_dropped(message: str) -> int | None:
    m = _DROPPED_RE.match(message)
    return int(m.group(1)) if m else None


class Topic(NamedTuple):
    """A channel of the log; its index in ``TOPICS`` is the hand-off's topic id."""

    topic: str
    schema_name: str
    schema_encoding: str  #: ``ros2msg`` or ``jsonschema``
    schema: str
    message_encoding: str  #: ``cdr`` or ``json``


TOPICS: tuple[Topic, ...] = (
    Topic("/step", STEP_SCHEMA_NAME, "ros2msg", STEP_MSGDEF, "cdr"),
    Topic("/can/rx", FRAME_SCHEMA_NAME, "ros2msg", FRAME_MSGDEF, "cdr"),
    Topic("/can/tx", FRAME_SCHEMA_NAME, "ros2msg", FRAME_MSGDEF, "cdr"),
    Topic("/observer/shape", SHAPE_SCHEMA_NAME, "ros2msg", SHAPE_MSGDEF, "cdr"),
    Topic("/events", LOG_SCHEMA_NAME, "jsonschema", json.dumps(LOG_JSONSCHEMA), "json"),
    Topic("/config", CONFIG_SCHEMA_NAME, "jsonschema", json.dumps(CONFIG_JSONSCHEMA), "json"),
)
TOPIC_ID = {t.topic: i for i, t in enumerate(TOPICS)}
