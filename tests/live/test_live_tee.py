"""LiveTee (the writer process's sink with a live view beside it) is a LogSink: what the
writer process asks of its McapSink it asks of the tee, the failure path too."""

from __future__ import annotations

import time

from beamrig.log.live_view import LiveTee
from beamrig.log.reader import recover
from beamrig.log.sink import McapSink, SinkSetup


class _Server:
    """What a tee uses of its LiveServer."""

    def __init__(self) -> None:
        self.early_decisions: list[tuple[str, str, str]] = []
        self.on_operator = None
        self.batches: list[bytes] = []
        self.closed = False

    def write_batch(self, batch: bytes) -> None:
        self.batches.append(batch)

    def close(self) -> None:
        self.closed = True


def _tee(tmp_path) -> LiveTee:
    setup = SinkSetup(path=str(tmp_path / "run.mcap"), config_json="{}", start_time_ns=time.time_ns())
    return LiveTee(McapSink(setup), _Server())


def test_the_close_metadata_goes_to_the_tee_s_file(tmp_path):
    tee = _tee(tmp_path)
    tee.closing["beamrig.reference"] = {"w_ref_m": "0.001"}
    assert tee.sink.closing == {"beamrig.reference": {"w_ref_m": "0.001"}}


def test_a_failed_write_with_a_live_view_leaves_the_file_as_a_crash_does(tmp_path):
    # the writer process abandons its sink when a write fails: with a live view too (the
    # tee had no abandon(), and the AttributeError vanished in the writer's suppress())
    tee = _tee(tmp_path)
    tee.abandon()
    assert tee.sink.file.closed
    contents = recover(tmp_path / "run.mcap", tmp_path / "recovered.mcap")
    assert contents.metadata["beamrig.recovery"]["source_clean"] == "False"
