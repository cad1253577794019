"""``beamrig demo``: the README's main job runs end to end and says where its outputs are."""

import json
import subprocess
import sys

import pytest

from beamrig.log.reader import read_log


@pytest.mark.slow
@pytest.mark.parametrize("mode", [[], ["--in-process"]])
def test_demo_runs_logs_and_plots(tmp_path, mode):
    log = tmp_path / "demo.mcap"
    proc = subprocess.run([sys.executable, "-m", "beamrig", "demo", "--duration", "2", "--rate", "50",
                           "--log", str(log), "--json", *mode],
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["fault"] is None and summary["log"] == str(log)
    assert summary["plant"]["drive_state"] == "DISABLED"
    assert summary["plant"]["final_l2_norm"] < summary["plant"]["initial_l2_norm"]
    assert len(summary["figure_files"]) >= 3
    for path in summary["figure_files"]:
        with open(path, "rb") as fh:
            assert fh.read(4) == b"\x89PNG"
    assert read_log(log).clean
