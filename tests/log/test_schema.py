"""The hand-packed CDR matches a generic ROS 2 serializer byte for byte; docs match the code."""

from __future__ import annotations

import re
import typing
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
# mcap-ros2-support's serializer is the independent reference for our packing.
from mcap_ros2._dynamic import serialize_dynamic

from beamrig.log.schema import (CDR_HEADER, FRAME_DTYPE, FRAME_MSGDEF, FRAME_STRUCT,
                                SHAPE_MSGDEF, STEP_DEFAULTS, STEP_DTYPE, STEP_FIELDS, STEP_MSGDEF,
                                STEP_NAMES, STEP_STRUCT, ShapeLayout, StepRecord, fields_from_msgdef,
                                unpack_shape)

DOCS = Path(__file__).resolve().parents[2] / "docs" / "log-format.md"

_VALUE = {
    "bool": st.booleans(),
    "uint8": st.integers(0, 2**8 - 1),
    "uint32": st.integers(0, 2**32 - 1),
    "uint64": st.integers(0, 2**64 - 1),
    "float32": st.floats(width=32, allow_nan=False),
    "float64": st.floats(allow_nan=False),
}
steps = st.fixed_dictionaries({f.name: _VALUE[f.ros_type] for f in STEP_FIELDS})


@settings(max_examples=50, deadline=None)
@given(steps)
def test_step_packing_equals_generic_cdr(step):
    reference = serialize_dynamic("beamrig_msgs/msg/Step", STEP_MSGDEF)["beamrig_msgs/msg/Step"]
    packed = STEP_STRUCT.pack(CDR_HEADER, *(step[n] for n in STEP_NAMES))
    assert packed == reference(step)
    row = np.frombuffer(packed, STEP_DTYPE)[0]
    assert {n: row[n].item() for n in STEP_NAMES} == step


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(0, 10**9 - 1), st.integers(0, 2**29 - 1),
       st.booleans(), st.booleans(), st.booleans(), st.binary(max_size=8))
def test_frame_packing_equals_generic_cdr(sec, nsec, can_id, rtr, ext, err, data):
    reference = serialize_dynamic("can_msgs/msg/Frame", FRAME_MSGDEF)["can_msgs/msg/Frame"]
    packed = FRAME_STRUCT.pack(CDR_HEADER, sec, nsec, 1, b"", can_id, rtr, ext, err, len(data), data)
    assert packed == reference({
        "header": {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": ""}, "id": can_id,
        "is_rtr": rtr, "is_extended": ext, "is_error": err, "dlc": len(data),
        "data": data.ljust(8, b"\0")})
    row = np.frombuffer(packed, FRAME_DTYPE)[0]
    assert (row["sec"], row["nanosec"], row["id"], row["dlc"]) == (sec, nsec, can_id, len(data))
    assert bytes(row["data"]) == data.ljust(8, b"\0")


def test_shape_packing_equals_generic_cdr():
    rng = np.random.default_rng(2)
    for n in (1, 2, 41):
        x, w_hat = rng.normal(size=n), rng.normal(size=n)
        reference = serialize_dynamic("beamrig_msgs/msg/Shape", SHAPE_MSGDEF)["beamrig_msgs/msg/Shape"]
        packed = ShapeLayout(x).pack(w_hat)
        assert packed == reference({"w_hat": list(w_hat), "x": list(x)})
        assert len(packed) == ShapeLayout(x).size
        got_w, got_x = unpack_shape(packed)
        np.testing.assert_array_equal(got_w, w_hat)
        np.testing.assert_array_equal(got_x, x)


def test_step_record_declares_the_step_fields():
    # StepRecord is written out (so mypy checks the loop's keywords): it must keep
    # STEP_FIELDS' names in order, a Python type per ROS type and STEP_DEFAULTS' defaults.
    python_type = {"bool": bool, "float32": float, "float64": float,
                   "uint8": int, "uint32": int, "uint64": int}
    hints = typing.get_type_hints(StepRecord)
    assert StepRecord._fields == STEP_NAMES
    assert [hints[f.name] for f in STEP_FIELDS] == [python_type[f.ros_type] for f in STEP_FIELDS]
    assert StepRecord._field_defaults == STEP_DEFAULTS


def test_msgdef_parses_back_to_the_field_table():
    parsed = fields_from_msgdef(STEP_MSGDEF)
    assert [(f.name, f.ros_type) for f in parsed] == [(f.name, f.ros_type) for f in STEP_FIELDS]


def test_docs_list_exactly_the_step_fields():
    text = DOCS.read_text()
    section = text.split("## `/step`", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| `(\w+)` \| (\w+) \|", section, re.M)
    assert rows == [(f.name, f.ros_type) for f in STEP_FIELDS]
