"""Guard rail: damaged log files through every log-reading CLI entry (issue 10).

A small real log, rewritten without chunks (so flipped bytes reach the decoders,
not only a chunk's CRC), is truncated at random offsets or has random bytes flipped, then
fed to ``log info``, ``log recover``, ``log export`` and ``replay``.  Property: the
exit status is 0, 1 or 2, with one ``error:`` line on failure — never an internal
error (a traceback with ``--debug``), never a partial output.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.writer import Writer

from beamrig import config
from beamrig.cli.main import main
from beamrig.log.writer import LogWriter
from beamrig.rig.loop_config import rig_config
from tests.conftest import CONFIGS

from .conftest import random_frame, random_step
from .tamper import rewritten

pytestmark = pytest.mark.long  # fuzzing: out of the default run, in .ci/run's -m long

RATE_HZ = 200
CYCLES = 12
EXAMPLES = 25  #: per entry point and damage kind: a few seconds in all

ACTIONS = {
    "info": lambda f, out: ["log", "info", f, "--json"],
    "recover": lambda f, out: ["log", "recover", f, "-o", out, "--force"],
    "csv": lambda f, out: ["log", "export", f, "--format", "csv", "-o", out, "--force"],
    "asc": lambda f, out: ["log", "export", f, "--format", "asc", "-o", out, "--force"],
    "candump": lambda f, out: ["log", "export", f, "--format", "candump", "-o", out, "--force"],
    "replay": lambda f, out: ["replay", f, "--json"],
}


@pytest.fixture(scope="module")
def small_path(tmp_path_factory) -> Path:
    """A dozen cycles of a real run's records (steps, shapes, frames, an event), unchunked."""
    cfg = rig_config(config.load(CONFIGS / "paper-observer.yaml", ["time.duration=1.0"]), RATE_HZ)
    path = tmp_path_factory.mktemp("fuzz") / "small.mcap"
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 1.0, cfg.nodes)
    with LogWriter(path, cfg, shape_x=x, compression="none", batch_period_s=0.01) as log:
        t0 = time.monotonic_ns()
        for k in range(CYCLES):
            t = t0 + k * 1_000_000_000 // RATE_HZ
            step = random_step(rng, k)
            step.update(t=k / RATE_HZ, phase=1)
            log.step(t, **step)
            log.shape(rng.normal(size=cfg.nodes), t)
            log.frame("rx", random_frame(rng, stamped=True), t)
            log.frame("tx", random_frame(rng, stamped=False), t)
        log.event("warning", "test.event", "a warning", t_ns=t0)
    return path


@pytest.fixture(scope="module")
def bare_path(small_path) -> Path:
    """The small log with every record bare: no chunk CRC stops a flipped byte."""
    return rewritten(small_path, small_path.with_name("bare.mcap"), chunked=False)


def _run(tmp_path, capsys, data: bytes, action: str) -> None:
    src = tmp_path / "damaged.mcap"
    out = tmp_path / "out.file"
    src.write_bytes(data)
    out.unlink(missing_ok=True)
    status = main(ACTIONS[action](str(src), str(out)))
    _, err = capsys.readouterr()
    assert status in (0, 1, 2), err
    assert "internal error" not in err and "Traceback" not in err
    if status == 2:
        assert err.startswith("error: ") and err.count("\n") == 1, err
        assert not out.exists()  # a failed recover/export leaves no partial output
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.endswith(".part")]
    assert not leftovers


def test_the_undamaged_log_passes_every_entry(bare_path, tmp_path, capsys):
    for action in ACTIONS:
        src = tmp_path / "small.mcap"
        src.write_bytes(bare_path.read_bytes())
        assert main(ACTIONS[action](str(src), str(tmp_path / "out.file"))) in (0, 1), action
        capsys.readouterr()


_SETTINGS = settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
                     suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.mark.parametrize("action", ACTIONS)
@_SETTINGS
@given(cut=st.floats(0.0, 1.0))
def test_truncated_anywhere(bare_path, tmp_path, capsys, action, cut):
    data = bare_path.read_bytes()  # (a path, not bytes, is what hypothesis prints on failure)
    _run(tmp_path, capsys, data[:int(cut * len(data))], action)


@pytest.mark.parametrize("action", ACTIONS)
@_SETTINGS
@given(flips=st.lists(st.tuples(st.floats(0.0, 1.0, exclude_max=True), st.integers(1, 255)),
                      min_size=1, max_size=8))
def test_flipped_bytes(bare_path, tmp_path, capsys, action, flips):
    data = bytearray(bare_path.read_bytes())
    for where, mask in flips:
        data[int(where * len(data))] ^= mask
    _run(tmp_path, capsys, bytes(data), action)


_METADATA_NAMES = ("beamrig", "beamrig.close", "beamrig.recovery", "config")
_ODD_VALUES = ("lots", "-1", "1e3", "", " 7", "٣", "0x10", "nan", "9" * 40)


@pytest.mark.parametrize("action", ACTIONS)
@_SETTINGS
@given(name=st.sampled_from(_METADATA_NAMES),
       key=st.one_of(st.sampled_from(("dropped_messages", "messages", "end_time_ns",
                                      "start_time_ns", "model.eps", "grid.dx", "source_clean")),
                     st.text(max_size=8)),
       value=st.one_of(st.sampled_from(_ODD_VALUES), st.text(max_size=12)))
def test_corrupt_metadata_values(small_path, tmp_path, capsys, action, name, key, value):
    bad = rewritten(small_path, tmp_path / "meta.mcap", metadata={name: {key: value}})
    _run(tmp_path, capsys, bad.read_bytes(), action)


@pytest.mark.parametrize("action", ACTIONS)
@_SETTINGS
@given(name=st.sampled_from(("beamrig_msgs/msg/Step", "beamrig_msgs/msg/Shape",
                             "can_msgs/msg/Frame", "foxglove.Log", "beamrig.Config")),
       text=st.one_of(st.binary(max_size=48), st.sampled_from((
           b"\xff\xfe", b"uint32 cycle\nuint32 cycle\n", b"float64 t\n", b"", b"bogus line\n"))))
def test_corrupt_schemas(small_path, tmp_path, capsys, action, name, text):
    bad = rewritten(small_path, tmp_path / "schema.mcap", schemas={name: text})
    _run(tmp_path, capsys, bad.read_bytes(), action)


@pytest.mark.parametrize("action", ACTIONS)
@pytest.mark.parametrize("damage", [
    {"metadata": {"beamrig.close": {"dropped_messages": "lots"}}},
    {"schemas": {"beamrig_msgs/msg/Step": b"\xff\xfe uint32 cycle\n"}},
])
def test_issue_cases_name_the_file_and_the_damage(small_path, tmp_path, capsys, action, damage):
    """Issue 10 item 14: one line naming the file and what is wrong, exit 2."""
    bad = rewritten(small_path, tmp_path / "bad.mcap", **damage)
    status = main(ACTIONS[action](str(bad), str(tmp_path / "out.file")))
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and err.startswith(f"error: {bad}: corrupt ")
    assert ("dropped_messages" in err) if "metadata" in damage else ("Step schema" in err)


def test_log_time_beyond_int64_is_corrupt(tmp_path, capsys):
    """Found by the byte flips: a log time with its top bit set (MCAP allows uint64)."""
    path = tmp_path / "late.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="beamrig test")
        schema = writer.register_schema("beamrig.Config", "jsonschema", b"{}")
        channel = writer.register_channel("/config", "json", schema)
        writer.add_message(channel, 2**63 + 5, b"{}", 0)
        writer.finish()
    for action in ("info", "csv", "replay"):
        assert main(ACTIONS[action](str(path), str(tmp_path / "out.file"))) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"error: {path}: corrupt message: log time") and err.count("\n") == 1
