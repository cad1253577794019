"""One short in-process demo per session: its log and the report ``demo`` wrote beside it."""

from __future__ import annotations

import json

import pytest

from beamrig.cli.main import main


@pytest.fixture(scope="session")
def demo_run(tmp_path_factory):
    """(log path, the demo's JSON summary) of a 1.5 s, 50 Hz in-process demo."""
    import contextlib
    import io

    log = tmp_path_factory.mktemp("report") / "demo.mcap"
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main(["demo", "--in-process", "--duration", "1.5", "--rate", "50",
                     "--set", "rig.max_missed_fraction=0.5",  # the report, not the timing, is tested
                     "--log", str(log), "--json"])
    assert code == 0
    return log, json.loads(out.getvalue())
