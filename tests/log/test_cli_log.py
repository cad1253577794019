"""``beamrig log info|recover|export`` on a good and on a truncated log."""

from __future__ import annotations

import csv
import json

import can

from beamrig.cli.main import main
from beamrig.log.reader import read_log
from beamrig.log.schema import STEP_NAMES

from .conftest import CYCLES


def test_info_json(written_log, capsys):
    assert main(["log", "info", str(written_log.path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["clean"] and info["close_reason"] == "closed" and info["dropped_messages"] == 0
    assert {c["topic"]: c["messages"] for c in info["channels"]}["/step"] == CYCLES
    assert info["faults"] == 1 and [e["name"] for e in info["events"]] == [
        "test.e50", "test.e150", "test.e250"]
    assert abs(info["duration_s"] - (CYCLES - 1) / 1000) < 1e-3


def test_info_table_on_a_truncated_log(written_log, tmp_path, capsys):
    cut = tmp_path / "cut.mcap"
    data = written_log.path.read_bytes()
    cut.write_bytes(data[:len(data) // 2])  # past the head (schemas, channels: the config's schema is ~20 kB)
    assert main(["log", "info", str(cut)]) == 0
    out = capsys.readouterr().out
    assert "closed cleanly    no — truncated" in out and "/step" in out


def test_recover_of_a_truncated_log(written_log, tmp_path, capsys):
    data = written_log.path.read_bytes()
    cut, fixed = tmp_path / "cut.mcap", tmp_path / "fixed.mcap"
    cut.write_bytes(data[:len(data) * 3 // 4])
    assert main(["log", "recover", str(cut), "-o", str(fixed)]) == 0
    assert "source stopped: truncated" in capsys.readouterr().out
    before, after = read_log(cut), read_log(fixed)
    assert after.clean and after.counts == before.counts
    assert (after.steps.data == before.steps.data).all()
    assert after.config == before.config and after.attachments == before.attachments


def test_export_csv(written_log, tmp_path):
    out = tmp_path / "steps.csv"
    assert main(["log", "export", str(written_log.path), "--format", "csv", "-o", str(out)]) == 0
    with open(out) as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["log_time_ns", *STEP_NAMES] and len(rows) == CYCLES
    for row, step in zip(rows[::37], written_log.steps[::37]):
        assert float(row["u"]) == step["u"] and int(row["cycle"]) == step["cycle"]
        assert int(row["overrun"]) == step["overrun"]


def test_export_candump_and_asc_read_back_with_python_can(written_log, tmp_path):
    sent = sorted([(t, d, m) for d in ("rx", "tx")
                   for t, m in zip(written_log.t_ns, written_log.frames[d])],
                  key=lambda r: (r[0], r[1]))
    data_frames = [(d, m) for _, d, m in sent if not m.is_error_frame]
    for fmt, reader in (("candump", can.CanutilsLogReader), ("asc", can.ASCReader)):
        out = tmp_path / f"frames.{fmt}"
        assert main(["log", "export", str(written_log.path), "--format", fmt, "-o", str(out)]) == 0
        got = [m for m in reader(out) if not m.is_error_frame]
        assert len(got) == len(data_frames), fmt
        for msg, (direction, orig) in zip(got, data_frames):
            assert msg.arbitration_id == orig.arbitration_id, fmt
            assert msg.is_rx == (direction == "rx"), fmt
            assert msg.is_remote_frame == orig.is_remote_frame, fmt
            if not orig.is_remote_frame:
                assert bytes(msg.data) == bytes(orig.data), fmt
