"""Every channel written by LogWriter reads back exactly, and decodes the way Foxglove does."""

from __future__ import annotations

import json

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from beamrig.log.reader import read_log
from beamrig.log.schema import LEVEL_NAMES, LOG_LEVELS, STEP_NAMES, TOPICS

from .conftest import CYCLES


@pytest.fixture(scope="module")
def contents(written_log):
    return read_log(written_log.path)


def test_file_is_clean_and_complete(contents, written_log):
    assert contents.clean and contents.stopped_because is None
    assert contents.close_reason == "closed"
    assert written_log.dropped == 0 and contents.dropped == 0
    assert contents.counts == {"/step": CYCLES, "/can/rx": CYCLES, "/can/tx": CYCLES,
                               "/observer/shape": CYCLES, "/events": 3, "/config": 1}


def test_steps_round_trip(contents, written_log):
    steps = contents.steps
    assert steps.data.dtype.names == STEP_NAMES
    np.testing.assert_array_equal(steps.log_time_ns,
                                  np.array(written_log.t_ns) + written_log.clock_offset_ns)
    for name in STEP_NAMES:
        np.testing.assert_array_equal(steps.data[name], [s[name] for s in written_log.steps],
                                      err_msg=name)


def test_shapes_round_trip(contents, written_log):
    np.testing.assert_array_equal(contents.shapes.data, np.stack(written_log.shapes))
    np.testing.assert_array_equal(contents.shape_x, written_log.x)


@pytest.mark.parametrize("direction", ["rx", "tx"])
def test_frames_round_trip(contents, written_log, direction):
    frames = contents.frames[direction].data
    sent = written_log.frames[direction]
    assert [int(i) for i in frames["id"]] == [m.arbitration_id for m in sent]
    assert list(frames["is_extended"]) == [m.is_extended_id for m in sent]
    assert list(frames["is_rtr"]) == [m.is_remote_frame for m in sent]
    assert list(frames["is_error"]) == [m.is_error_frame for m in sent]
    assert list(frames["dlc"]) == [m.dlc for m in sent]
    for row, msg in zip(frames, sent):
        assert bytes(row["data"]) == bytes(msg.data).ljust(8, b"\0")
    stamps = frames["sec"] + frames["nanosec"] / 1e9
    if direction == "rx":  # the driver's timestamp, to the ns
        np.testing.assert_allclose(stamps, [m.timestamp for m in sent], rtol=0, atol=1e-6)
    else:  # no timestamp on the frame: the log time
        np.testing.assert_array_equal(frames["sec"].astype(np.int64) * 10**9 + frames["nanosec"],
                                      contents.frames["tx"].log_time_ns)


def test_events_config_metadata_attachment(contents, written_log):
    assert [(e.log_time_ns, e.level, e.name, e.message) for e in contents.events] == [
        (t + written_log.clock_offset_ns, level, name, message)
        for t, level, name, message in written_log.events]
    assert contents.config == json.loads(json.dumps(written_log.config))
    assert json.loads(contents.attachments["config.json"]) == contents.config
    assert contents.metadata["config"]["control.c1"] == str(written_log.config["control"]["c1"])
    meta = contents.metadata["beamrig"]
    assert meta["kernel_cache_key"] == "k123" and meta["bus"] == "vcan0"
    for key in ("version.beamrig", "version.numpy", "version.numba", "version.python-can",
                "version.mcap", "version.python", "host", "start_time", "git_revision"):
        assert key in meta
    assert meta["version.mcap"] != ""


def test_ros2_channels_decode_like_foxglove(written_log, contents):
    """mcap-ros2-support (Foxglove's decoding rules) reads every CDR message back."""
    decoded: dict[str, list] = {}
    with open(written_log.path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=[t.topic for t in TOPICS if t.message_encoding == "cdr"]):
            decoded.setdefault(channel.topic, []).append(msg)
    for k in (0, CYCLES // 2, CYCLES - 1):
        step = decoded["/step"][k]
        for name in STEP_NAMES:
            assert getattr(step, name) == written_log.steps[k][name], name
        assert list(decoded["/observer/shape"][k].w_hat) == list(written_log.shapes[k])
        assert list(decoded["/observer/shape"][k].x) == list(written_log.x)
        frame, sent = decoded["/can/rx"][k], written_log.frames["rx"][k]
        assert (frame.id, frame.dlc, frame.is_extended, frame.is_rtr, frame.is_error) == (
            sent.arbitration_id, sent.dlc, sent.is_extended_id, sent.is_remote_frame,
            sent.is_error_frame)
        assert bytes(frame.data)[:len(sent.data)] == bytes(sent.data)  # RTR frames carry no data
        assert frame.header.frame_id == ""
    assert {t: len(v) for t, v in decoded.items()} == {
        "/step": CYCLES, "/can/rx": CYCLES, "/can/tx": CYCLES, "/observer/shape": CYCLES}


def test_json_channels_validate_against_their_schemas(written_log):
    with open(written_log.path, "rb") as f:
        reader = make_reader(f)
        checked = 0
        for schema, channel, message in reader.iter_messages(topics=["/events", "/config"]):
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            jsonschema.validate(json.loads(message.data), json.loads(schema.data))
            checked += 1
    assert checked == 4


def test_log_schema_rejects_a_malformed_event():
    schema = json.loads(next(t.schema for t in TOPICS if t.topic == "/events"))
    good = {"timestamp": {"sec": 1, "nsec": 2}, "level": LOG_LEVELS["error"], "message": "m",
            "name": "n", "file": "", "line": 0}
    jsonschema.validate(good, schema)
    for bad in ({**good, "level": 9}, {**good, "message": 3},
                {**good, "timestamp": {"sec": 1, "nsec": 10**9}}):
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(bad, schema)
    assert set(LEVEL_NAMES.values()) == set(LOG_LEVELS)
