"""``beamrig demo``: the README's main job runs end to end and says where its outputs are."""

import json
import subprocess
import sys

import numpy as np
import pytest

from beamrig import config
from beamrig.cli.live import DEFAULT_RIG_CONFIG
from beamrig.log.reader import read_log
from beamrig.model.beam import settling_time
from beamrig.rig.phase import Phase
from tests.socketcan.offline_reference import offline_reference, replay_commands


#: These tests are about the run's outputs, not its timing: a busy CI host overruns a few
#: cycles of a short run, which the verdict (rig/verdict.py) rightly calls degraded.
_NOT_TIMING = ("--set", "rig.max_missed_fraction=0.5")


def _demo(tmp_path, *args: str) -> tuple[dict, object]:
    log = tmp_path / "demo.mcap"
    proc = subprocess.run([sys.executable, "-m", "beamrig", "demo", "--log", str(log), "--json",
                           *_NOT_TIMING, *args],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["fault"] is None and summary["log"] == str(log)
    return summary, log


@pytest.mark.slow
@pytest.mark.parametrize("mode", [[], ["--in-process"]])
def test_demo_runs_logs_and_plots(tmp_path, mode):
    summary, log = _demo(tmp_path, "--duration", "2", "--rate", "50", *mode)
    assert summary["plant"]["drive_state"] == "DISABLED"
    assert summary["plant"]["rate_hz"] == 50  # the plant steps the loop's period
    assert summary["plant"]["final_l2_norm"] < summary["plant"]["initial_l2_norm"]
    assert len(summary["figure_files"]) >= 3
    for path in summary["figure_files"]:
        with open(path, "rb") as fh:
            assert fh.read(4) == b"\x89PNG"
    assert read_log(log).clean
    assert read_log(log).config["sim"]["scheme"] == "energy"  # the plant's scheme, not the config's
    assert summary["result"] == "ok" and summary["log_failure"] is None


@pytest.mark.slow
def test_demo_settles_as_the_same_loop_offline(tmp_path):
    """The plant's settling time is the one of the offline plant under the run's logged
    commands (what the lockstep plant is, if it steps the SYNC's period); and close to the
    same loop closed offline.  A plant stepping the wrong period settles never (it
    reported ``nan`` when it stepped 1 ms per 10 ms SYNC)."""
    rate = 50.0
    summary, log = _demo(tmp_path, "--duration", "10", "--rate", str(rate), "--in-process")
    plant = summary["plant"]
    steps = read_log(log).steps.data
    cfg = config.load(DEFAULT_RIG_CONFIG)
    t = np.arange(steps.size) / rate
    under_commands = replay_commands(cfg, rate, steps["u_n"])
    closed_loop = offline_reference(cfg, rate, steps["phase"] == Phase.RUNNING, through_codec=True)
    expected = settling_time(t, under_commands.norm)
    assert np.isfinite(expected) and expected < 10.0
    # a command that reached the plant after the next SYNC (a stalled thread) shifts it slightly
    assert plant["settling_time_s"] == pytest.approx(expected, abs=0.1)
    # held samples (a reply after its collect window) make the live loop differ a little
    assert plant["settling_time_s"] == pytest.approx(settling_time(t, closed_loop.norm), abs=0.5)
    assert plant["drive_state"] == "DISABLED"
