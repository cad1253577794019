"""The README's test command is the default run without the long tests; .ci/run runs both."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_the_default_run_leaves_out_the_long_tests_and_ci_runs_them():
    tomllib = pytest.importorskip("tomllib", reason="Python 3.11+ reads pyproject.toml")

    options = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert "-m 'not long'" in options["addopts"]
    assert any(marker.startswith("long:") for marker in options["markers"])
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert any(line.startswith("python3 -m pytest -q -m long") for line in ci)
