"""Truncated, corrupt and foreign files: partial contents or a LogFormatError, never a traceback."""

from __future__ import annotations

import struct
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from beamrig.cli.main import main
from beamrig.errors import LogFormatError
from beamrig.log.reader import read_log, recover
from beamrig.log.schema import STEP_NAMES
from beamrig.log.writer import LogWriter

PNG = b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDR" + bytes(17)


@pytest.fixture(scope="module")
def chunked_log(tmp_path_factory):
    """A 0.4 s log flushed every 20 ms: many chunks to cut through."""
    path = tmp_path_factory.mktemp("chunked") / "chunked.mcap"
    fields = dict.fromkeys(STEP_NAMES, 0)
    with LogWriter(path, {"a": 1}, batch_period_s=0.01, flush_period_s=0.02) as log:
        for k in range(400):
            log.step(**{**fields, "cycle": k})
            time.sleep(1e-3)
        log.event("error", "fault.test", "the end")
    return path


def _foreign_mcap(path):
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="someone-else 1.0")
        writer.finish()


@pytest.mark.parametrize("name, data, why", [
    ("empty.mcap", b"", "empty file"),
    ("random.mcap", bytes(np.random.default_rng(1).integers(0, 256, 4096, dtype=np.uint8)),
     "not an MCAP file"),
    ("image.png", PNG, "not an MCAP file"),
    ("magic_only.mcap", b"\x89MCAP0\r\n", "header unreadable"),
    ("garbage_after_magic.mcap", b"\x89MCAP0\r\n" + b"\xff" * 64, "header unreadable"),
])
def test_foreign_or_corrupt_file_is_a_log_format_error(tmp_path, name, data, why):
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(LogFormatError, match=why) as err:
        read_log(path)
    assert str(path) in str(err.value)


def test_mcap_from_another_tool_is_refused(tmp_path):
    path = tmp_path / "other.mcap"
    _foreign_mcap(path)
    with pytest.raises(LogFormatError, match="not a beamrig log.*someone-else"):
        read_log(path)


def test_every_truncation_reads_a_prefix(chunked_log, tmp_path):
    data = chunked_log.read_bytes()
    full = read_log(chunked_log)
    assert full.clean and len(full.steps) == 400
    previous = 0
    cut_path = tmp_path / "cut.mcap"
    for cut in np.linspace(40, len(data) - 1, 60).astype(int):
        cut_path.write_bytes(data[:cut])
        contents = read_log(cut_path)
        assert not contents.clean and contents.stopped_because.startswith("truncated")
        cycles = contents.steps.data["cycle"]
        assert list(cycles) == list(range(len(cycles)))  # a prefix, in order
        assert len(cycles) >= previous
        previous = len(cycles)
    assert previous > 350  # the last cut loses only the tail


def test_zeroed_bytes_in_a_chunk_stop_reading_there(chunked_log, tmp_path):
    with open(chunked_log, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    middle = chunks[len(chunks) // 2]
    end = middle.chunk_start_offset + middle.chunk_length  # zero the last compressed bytes
    data = bytearray(chunked_log.read_bytes())
    data[end - 16:end] = bytes(16)
    path = tmp_path / "flipped.mcap"
    path.write_bytes(bytes(data))
    contents = read_log(path)
    assert not contents.clean and contents.stopped_because.startswith("corrupt")
    assert 0 < len(contents.steps) < 400
    assert list(contents.steps.data["cycle"]) == list(range(len(contents.steps)))


def test_recover_refuses_to_overwrite_its_input(chunked_log):
    before = chunked_log.read_bytes()
    with pytest.raises(LogFormatError, match="same file"):
        recover(chunked_log, chunked_log, overwrite=True)
    assert chunked_log.read_bytes() == before


@pytest.mark.parametrize("content", [b"", PNG, b"\x89MCAP0\r\n" + b"\x01" * 40])
@pytest.mark.parametrize("action", [["info"], ["info", "--json"], ["export", "--format", "csv"],
                                    ["recover", "-o", "OUT"]])
def test_cli_reports_bad_files_without_traceback(tmp_path, capsys, content, action):
    path = tmp_path / "bad.mcap"
    path.write_bytes(content)
    argv = ["log", action[0], str(path), *[str(tmp_path / "out") if a == "OUT" else a
                                          for a in action[1:]]]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and str(path) in err and "Traceback" not in err
