"""Outputs never destroy data: an existing log is refused unless asked to overwrite it."""

from __future__ import annotations

import os

import pytest

from beamrig.errors import LogFormatError, OutputExistsError
from beamrig.log.output import atomic_output
from beamrig.log.writer import LogWriter


def test_log_writer_refuses_an_existing_file(tmp_path):
    path = tmp_path / "keep.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(OutputExistsError, match=r"keep\.mcap.*--force"):
        LogWriter(path, {"a": 1})
    assert path.read_bytes() == b"precious"


def test_log_writer_overwrites_when_asked(tmp_path):
    path = tmp_path / "keep.mcap"
    path.write_bytes(b"precious")
    with LogWriter(path, {"a": 1}, overwrite=True):
        pass
    assert path.read_bytes().startswith(b"\x89MCAP0\r\n")


def test_atomic_output_refuses_a_hard_link_of_its_input(tmp_path):
    src = tmp_path / "t.mcap"
    src.write_bytes(b"input")
    os.link(src, tmp_path / "h.mcap")
    for out in (src, tmp_path / "h.mcap"):
        with pytest.raises(LogFormatError, match="same file"):
            with atomic_output(out, inputs=[src]) as tmp:
                tmp.write_bytes(b"x")
    assert src.read_bytes() == b"input"


def test_atomic_output_leaves_nothing_on_failure(tmp_path):
    out = tmp_path / "out.csv"
    out.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with atomic_output(out) as tmp:
            tmp.write_bytes(b"partial")
            raise RuntimeError("boom")
    assert out.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]


def test_atomic_output_without_overwrite_refuses_a_file_that_appears(tmp_path):
    out = tmp_path / "new.log"
    with pytest.raises(OutputExistsError):
        with atomic_output(out, overwrite=False) as tmp:
            tmp.write_bytes(b"mine")
            out.write_bytes(b"theirs")  # another process got there first
    assert out.read_bytes() == b"theirs"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.log"]
