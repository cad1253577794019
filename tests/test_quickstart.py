"""The README's Quickstart runs as written (its main job; the install is the environment's).

The first Quickstart line is ``pip install … && beamrig demo``: the test checks the
install half names this checkout's extras and runs the second half exactly, in a fresh
directory, as ``python3 -m beamrig`` (this checkout's source first).  The second line is
the test command itself (``tests/test_docs.py`` checks that ``.ci/run`` runs it).
"""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _quickstart() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = re.search(r"(?ms)^## Quickstart\n.*?^```sh\n(.*?)^```", text).group(1)
    return [line for line in block.splitlines() if line.strip()]


@pytest.mark.long
def test_the_quickstart_main_job_runs_as_written(tmp_path):
    install, _, job = _quickstart()[0].partition(" && ")
    assert shlex.split(install)[:3] == ["pip", "install", "-e"]
    argv = shlex.split(job)
    assert argv[0] == "beamrig"
    proc = subprocess.run([sys.executable, "-m", *argv], cwd=tmp_path, capture_output=True, text=True,
                          timeout=600)
    logs = list((tmp_path / "runs").glob("demo-*.mcap"))
    assert len(logs) == 1 and logs[0].with_suffix(".html").exists(), proc.stdout[-2000:] + proc.stderr[-2000:]
    result = next((line for line in proc.stdout.splitlines() if line.startswith("result: ")), "")
    reasons = result.removeprefix("result: degraded: ").split("; ") if result.startswith("result: degraded") else []
    timing = r"missed \d+ cycles \(.*\)|\d+ of \d+ cycles overran \(.*\)"
    if proc.returncode == 1 and reasons and all(re.fullmatch(timing, r) for r in reasons):
        # the run itself worked: the host could not keep the real-time rate (rig/verdict.py)
        pytest.skip(f"needs a quieter host: {result}")
    assert proc.returncode == 0 and result == "result: ok", proc.stdout[-2000:] + proc.stderr[-2000:]


@pytest.mark.parametrize("argv", [["--help"], ["modes", "embedded:paper", "--json"],
                                  ["simulate", "embedded:paper", "--set", "time.duration=0.5", "--json"]],
                         ids=["help", "modes", "simulate"])
def test_the_short_examples_run(argv, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "beamrig", *argv], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
