"""frames.py, the DBC, the generated C code and PROTOCOL.md describe the same protocol."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from beamrig.protocol import frames as F

from .conftest import FIRMWARE


def test_dbc_matches_frame_table(db):
    assert sorted(m.frame_id for m in db.messages) == sorted(F.BY_ID)
    for frame in F.FRAMES:
        message = db.get_message_by_frame_id(frame.can_id)
        assert message.name == frame.name
        assert message.length == frame.dlc
        assert not message.is_extended_frame
        if frame.sender is None:
            assert set(message.senders) == {n.name for n in F.Node}
        else:
            assert message.senders == [frame.sender.name]
        names = [s.name for s in message.signals]
        expected = (["crc", "counter"] if frame.protected else []) + [s.name for s in frame.signals]
        assert sorted(names) == sorted(expected)
        for sig in frame.signals:
            dbc_sig = message.get_signal_by_name(sig.name)
            assert (dbc_sig.start, dbc_sig.length, dbc_sig.is_signed, dbc_sig.byte_order) == (
                sig.start, sig.length, sig.signed, "little_endian"), (frame.name, sig.name)
            assert dbc_sig.scale == sig.scale and dbc_sig.offset == 0
            assert dbc_sig.unit in (sig.unit, None)
            assert round(dbc_sig.minimum / sig.scale) == sig.raw_minimum
            assert round(dbc_sig.maximum / sig.scale) == sig.raw_maximum
            if sig.choices is not None:
                assert {int(k): str(v) for k, v in dbc_sig.choices.items()} == {
                    int(c): c.name for c in sig.choices}
        if frame.protected:
            crc, counter = message.get_signal_by_name("crc"), message.get_signal_by_name("counter")
            assert (crc.start, crc.length, counter.start, counter.length) == (0, 8, 8, 4)


def test_signals_fit_their_frame_without_overlap():
    for frame in F.FRAMES:
        used = set(range(12)) if frame.protected else set()  # CRC byte + counter nibble
        for sig in frame.signals:
            bits = set(range(sig.start, sig.start + sig.length))
            assert not bits & used, (frame.name, sig.name)
            assert max(bits) < 8 * frame.dlc
            used |= bits


def test_every_value_range_is_representable_and_resolution_meets_the_spec():
    for frame in F.FRAMES:
        for sig in frame.signals:
            capacity = (-(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1) if sig.signed else (
                0, (1 << sig.length) - 1)
            assert capacity[0] <= sig.raw_minimum <= sig.raw_maximum <= capacity[1], sig.name
    resolution = {sig.name: sig.scale for frame in F.FRAMES for sig in frame.signals}
    assert resolution["tip_displacement"] <= 1e-6 and resolution["base_position"] <= 1e-6
    assert resolution["tip_rotation"] <= 10e-6
    assert resolution["force"] <= 1e-3 and resolution["applied_force"] <= 1e-3


def test_data_ids_are_distinct_across_all_frames_and_counters():
    ids = [d for frame in F.FRAMES for d in frame.data_ids]
    assert len(ids) == len(set(ids)) == 16 * sum(f.protected for f in F.FRAMES)
    assert all(0 <= d <= 0xFF for d in ids)


def test_reserved_ranges_hold_no_assigned_id():
    for low, high, _ in F.RESERVED_RANGES:
        assert not [i for i in F.BY_ID if low <= i <= high], (hex(low), hex(high))


def test_priorities_follow_the_deadlines():
    """Deadline-monotonic: e-stop, then SYNC, then the cycle frames in the order they are due."""
    order = [F.ESTOP, F.SYNC, F.TIP_SENSOR, F.BASE_ENCODER, F.FORCE_COMMAND, F.DRIVE_STATUS]
    assert [f.can_id for f in order] == sorted(f.can_id for f in order)


def test_bus_load_of_one_cycle_fits_1khz_with_margin():
    assert (F.wire_bits(8, worst_case=False), F.wire_bits(8)) == (111, 135)
    worst = F.cycle_wire_time_s(1e-3)
    assert worst < 0.7e-3  # ≥ 30 % of the cycle left even with worst-case stuffing
    assert F.cycle_wire_time_s(1e-3, with_tip_rate=True) < 0.85e-3
    assert F.cycle_wire_time_s(1e-3, worst_case=False) < worst


def test_generated_dbc_and_c_code_are_current():
    result = subprocess.run([sys.executable, str(FIRMWARE / "regenerate.py"), "--check"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_c_e2e_header_matches_frame_table():
    header = (FIRMWARE / "c" / "beamrig_e2e.h").read_text()
    defines = dict(re.findall(r"#define BEAMRIG_E2E_INDEX_(\w+) (\d+)u", header))
    assert {name: int(v) for name, v in defines.items()} == {
        f.name: f.e2e_index for f in F.FRAMES if f.protected}
    version = re.search(r"#define BEAMRIG_PROTOCOL_VERSION (\d+)u", header)
    assert int(version.group(1)) == F.PROTOCOL_VERSION


def test_protocol_md_lists_every_frame_with_its_id():
    text = (FIRMWARE / "PROTOCOL.md").read_text()
    for frame in F.FRAMES:
        row = re.search(rf"^\|\s*`?0x{frame.can_id:03X}`?\s*\|\s*`?{frame.name}`?\s*\|", text, re.M)
        assert row, f"{frame.name} (0x{frame.can_id:03X}) missing from the ID table"
    for constant in ("COMMAND_TIMEOUT_CYCLES", "ARM_CYCLES", "SENSOR_TIMEOUT_CYCLES"):
        assert f"{constant} = {getattr(F, constant)}" in text


@pytest.mark.parametrize("node", list(F.Node))
def test_consumed_ids_never_include_own_frames(node):
    own = {f.can_id for f in F.FRAMES if f.sender is node}
    assert not own & set(F.consumed_ids(node))
    assert F.ESTOP.can_id in F.consumed_ids(node)


def test_the_rig_config_defaults_are_the_spec_deadlines():
    from beamrig.config import RigConfig

    assert RigConfig().collect_window == F.COLLECT_DEADLINE < F.COMMAND_DEADLINE < 1
    assert f"`COLLECT_DEADLINE = {F.COLLECT_DEADLINE}`" in (FIRMWARE / "PROTOCOL.md").read_text()


def test_every_fault_code_agrees_across_the_spec_the_dbc_the_c_code_and_the_vectors(db):
    """Issue 22: PROTOCOL.md's text said 0..14 where its table, the DBC and the code had more."""
    codes = {int(c): c.name for c in F.FaultCode}
    text = (FIRMWARE / "PROTOCOL.md").read_text()
    table = dict(re.findall(r"^\| (\d+) \| ([A-Z_]+) \|", text.split("### Fault codes", 1)[1].split("###")[0], re.M))
    assert {int(k): v for k, v in table.items()} == codes
    # every FaultCode field of the frame tables states the whole range
    ranges = re.findall(r"`FaultCode` \| (\d+)\.\.(\d+)", text)
    assert len(ranges) == 3 and set(ranges) == {("0", str(max(codes)))}
    fields = [(m, s) for m in db.messages for s in m.signals if s.name in ("fault", "reason")]
    assert fields and all({int(k): str(v) for k, v in s.choices.items()} == codes for _, s in fields)
    header = (FIRMWARE / "c" / "beamrig.h").read_text()
    for message, signal in fields:
        prefix = f"BEAMRIG_{message.name}_{signal.name}_".upper()
        defined = {int(v): n for n, v in re.findall(rf"#define {prefix}(\w+)_CHOICE \((\d+)u\)", header)}
        assert defined == codes, message.name
    vectors = json.loads((FIRMWARE / "vectors.json").read_text())
    seen = [f["values"][k] for case in vectors["cases"] for f in case["frames"]
            for k in ("fault", "reason") if k in f.get("values", {})]
    assert seen and all(v in codes for v in seen)
