"""``docs/notebooks/first-steps.ipynb`` runs top to bottom against this source tree
(issue 25 item 5): simulate, a live demo, the log as arrays, exact and what-if replay."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "docs" / "notebooks" / "first-steps.ipynb"


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_the_first_steps_notebook_runs(tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    src = str(NOTEBOOK.parents[2] / "src")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # the notebook's run log goes here
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert not any(c.get("outputs") for c in nb.cells if c.cell_type == "code")  # shipped clean
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "exact replay: max |dU| = 0.0 N, consistent: True" in text
    assert "'control.c1': (1.75, 3.0)" in text
    assert sum(o.get("output_type") == "display_data" for c in nb.cells if c.cell_type == "code"
               for o in c.outputs) == 3  # the three figures
