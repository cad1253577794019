"""ruff and mypy pass with the rule sets pyproject.toml states (``.ci/run`` runs them too)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _have(module: str) -> bool:
    return subprocess.run([sys.executable, "-m", module, "--version"], capture_output=True).returncode == 0


@pytest.mark.skipif(shutil.which("ruff") is None and not _have("ruff"),
                    reason="ruff not installed (pip install -e '.[lint]')")
def test_ruff_passes():
    proc = subprocess.run([sys.executable, "-m", "ruff", "check", "src", "tests", "tools"], cwd=ROOT,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
@pytest.mark.skipif(not _have("mypy"), reason="mypy not installed (pip install -e '.[lint]')")
def test_mypy_strict_passes_on_the_listed_modules():
    proc = subprocess.run([sys.executable, "-m", "mypy"], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "no issues found" in proc.stdout
