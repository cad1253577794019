"""The live loop with the modal observer: a short lockstep run on a virtual bus, the log
records which observer ran, and the replay recomputes every command exactly."""

import numpy as np
import pytest

from beamrig.log.reader import read_log
from beamrig.replay import replay
from beamrig.rig.controller import open_controller_log
from beamrig.rig.loop_config import rig_config
from tests.rig.live import rig_cfg, run_pair


@pytest.fixture(scope="module")
def modal_run(tmp_path_factory):
    cfg = rig_config(rig_cfg("observer.kind=modal"))
    path = tmp_path_factory.mktemp("modal") / "run.mcap"
    with open_controller_log(path, cfg, "virtual") as log:
        summary, node, _ = run_pair(cfg, duration_s=2.0, log=log)
    return cfg, summary, node, path


def test_loop_runs_the_modal_observer(modal_run):
    cfg, summary, node, path = modal_run
    assert summary["fault"] is None, summary["fault_message"]
    assert summary["observer_kind"] == "modal" and node.compute.kind == "modal"
    obs = node.compute.observer  # ε = 1 at 50 Hz: the modes with ω below π/(2Δt) = 78.5
    assert obs.modes == 22 and obs.model.omega[-1] < 78.5 < obs.model.all_omega[22]
    contents = read_log(path)
    assert contents.metadata["beamrig"]["observer_kind"] == "modal"
    steps = contents.steps.data
    assert len(steps) == summary["cycles"] and np.abs(steps["u_n"]).max() > 0.01
    assert np.all(np.isfinite(steps["v_hat"])) and steps["v_hat"].max() > 0


def test_replay_of_the_modal_log_is_exact(modal_run):
    _, _, _, path = modal_run
    result = replay(path)
    assert result.max_abs_command_diff == 0.0
