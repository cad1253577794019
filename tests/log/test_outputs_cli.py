"""``log recover`` / ``log export`` never destroy their input, never leave a partial output,
and export frames with monotonic time stamps, the run's start date, channel and interface."""

from __future__ import annotations

import datetime
import os

import can
import pytest

from beamrig.cli.main import main
from beamrig.log.export import frame_messages
from beamrig.log.reader import read_log


@pytest.fixture
def log_copy(written_log, tmp_path):
    path = tmp_path / "t.mcap"
    path.write_bytes(written_log.path.read_bytes())
    return path


def _one_error(capsys, *needles):
    out, err = capsys.readouterr()
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err
    for needle in needles:
        assert needle in err
    return err


@pytest.mark.parametrize("link", ["same", "hard", "symlink"])
@pytest.mark.parametrize("action", [["recover", "-o"], ["export", "--format", "csv", "-o"]])
def test_output_that_is_the_input_is_refused(log_copy, capsys, link, action):
    before = log_copy.read_bytes()
    out = log_copy.with_name("h.mcap")
    if link == "same":
        out = log_copy
    elif link == "hard":
        os.link(log_copy, out)
    else:
        out.symlink_to(log_copy)
    assert main(["log", action[0], str(log_copy), *action[1:], str(out), "--force"]) == 2
    _one_error(capsys, "same file")
    assert log_copy.read_bytes() == before


@pytest.mark.parametrize("action", [["recover", "-o"], ["export", "--format", "asc", "-o"]])
def test_existing_output_needs_force(log_copy, tmp_path, capsys, action):
    out = tmp_path / "existing"
    out.write_bytes(b"keep me")
    assert main(["log", action[0], str(log_copy), *action[1:], str(out)]) == 2
    _one_error(capsys, str(out), "--force")
    assert out.read_bytes() == b"keep me"
    assert main(["log", action[0], str(log_copy), *action[1:], str(out), "--force"]) == 0
    assert out.read_bytes() != b"keep me"


def test_failed_recover_leaves_no_output(tmp_path, capsys):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"\x01" * 40)
    assert main(["log", "recover", str(bad), "-o", str(tmp_path / "out.mcap")]) == 2
    _one_error(capsys, str(bad))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.mcap"]


def test_asc_export_is_monotonic_with_the_runs_date_and_channel(written_log, tmp_path):
    out = tmp_path / "f.asc"
    assert main(["log", "export", str(written_log.path), "--format", "asc", "-o", str(out),
                 "--channel", "3"]) == 0
    text = out.read_text()
    start = read_log(written_log.path).metadata["beamrig"]["start_time_ns"]
    when = datetime.datetime.fromtimestamp(int(start) / 1e9)
    expected = when.strftime(can.ASCWriter.FORMAT_DATE.format(when.microsecond // 1000))
    assert text.splitlines()[0] == f"date {expected}"  # to the ms: not the export's time
    frames = list(can.ASCReader(out))
    stamps = [m.timestamp for m in frames]
    assert len(frames) > 100 and stamps == sorted(stamps)
    assert {m.channel for m in frames if not m.is_error_frame} == {2}  # ASC 3, python-can 0-based


def test_candump_export_uses_log_time_and_the_interface(written_log, tmp_path):
    out = tmp_path / "f.log"
    assert main(["log", "export", str(written_log.path), "--format", "candump", "-o", str(out),
                 "--interface", "vcan1"]) == 0
    frames = list(can.CanutilsLogReader(out))
    stamps = [m.timestamp for m in frames]
    assert stamps == sorted(stamps)
    assert {m.channel for m in frames if not m.is_error_frame} == {"vcan1"}
    logged = frame_messages(read_log(written_log.path))
    assert stamps == pytest.approx([m.timestamp for m in logged], abs=1e-6)


@pytest.mark.parametrize("argv, needle", [
    (["--interface", "a-very-long-interface-name"], "--interface"),
    (["--interface", "can 0"], "--interface"),
    (["--channel", "0"], "--channel"),
    (["--channel", "x"], "--channel"),
])
def test_bad_channel_or_interface_is_one_line(written_log, tmp_path, capsys, argv, needle):
    out = tmp_path / "f.log"
    with pytest.raises(SystemExit) as exit_:  # an argparse error
        main(["log", "export", str(written_log.path), "--format", "candump", "-o", str(out), *argv])
    assert exit_.value.code == 2
    _one_error(capsys, needle)
    assert not out.exists()
