"""tests/conftest.py's ``quiet`` lock: under the default run's two pytest-xdist workers a test
marked ``quiet`` overlaps no other test, while unmarked tests of two files run side by side."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_SPAN = textwrap.dedent("""
    import os, time

    import pytest


    def span(name):
        start = time.monotonic()
        time.sleep(0.4)
        with open(os.environ["QUIET_LOG"], "a") as log:
            log.write(f"{name} {start} {time.monotonic()}\\n")
""")


def test_a_quiet_test_runs_alone_and_the_others_side_by_side(tmp_path):
    (tmp_path / "conftest.py").write_text("from tests.conftest import _quiet_when_marked  # noqa: F401\n")
    (tmp_path / "spans.py").write_text(_SPAN)
    (tmp_path / "test_a.py").write_text(textwrap.dedent("""
        import pytest
        from spans import span

        def test_a1(): span("a1")
        def test_a2(): span("a2")

        @pytest.mark.quiet
        def test_quiet(): span("quiet")

        def test_a3(): span("a3")
    """))
    (tmp_path / "test_b.py").write_text("from spans import span\n\n" + "".join(
        f"def test_b{k}(): span('b{k}')\n" for k in range(6)))
    log = tmp_path / "spans.log"
    env = {**os.environ, "QUIET_LOG": str(log), "PYTHONPATH": os.pathsep.join([str(ROOT), str(tmp_path)])}
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", "2",
                          "--dist", "loadfile", "-o", "markers=quiet: runs alone", str(tmp_path)],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    spans = {name: (float(start), float(end)) for name, start, end in
             (line.split() for line in log.read_text().splitlines())}
    assert len(spans) == 10

    def overlap(x, y):
        return spans[x][0] < spans[y][1] and spans[y][0] < spans[x][1]

    assert not [other for other in spans if other != "quiet" and overlap("quiet", other)], spans
    # without the lock they would all overlap: the two files did run at once
    assert any(overlap(f"a{i}", f"b{k}") for i in (1, 2, 3) for k in range(6)), spans
