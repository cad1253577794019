"""A run through the CiA 402 drive logs like a native one: PDOs and SYNC in the frames,
W from 0x6064 in /step, and an exact replay (max_abs_command_diff 0)."""

from beamrig.cia402 import objects as O
from beamrig.log.reader import read_log
from beamrig.replay.run import replay
from beamrig.rig.controller import open_controller_log
from beamrig.rig.loop_config import rig_config
from tests.cia402.helpers import run_loop
from tests.rig.live import rig_cfg


def test_cia402_log_replays_exactly(tmp_path):
    cfg = rig_config(rig_cfg("rig.drive=cia402"))
    path = tmp_path / "run.mcap"
    with open_controller_log(path, cfg, "virtual") as log:
        summary, node, plant, _ = run_loop(cfg, duration_s=1.0, log=log)
    assert summary["fault"] is None, summary["fault_message"]
    contents = read_log(path)
    n = cfg.rig.cia402.node_id
    assert {O.SYNC_ID, O.RPDO1_BASE + n} <= set(contents.frames["tx"].data["id"].tolist())
    assert {O.TPDO1_BASE + n, O.TPDO2_BASE + n} <= set(contents.frames["rx"].data["id"].tolist())
    assert len(contents.steps.data) == summary["cycles"]
    assert abs(contents.steps.data["base_w_m"][-1] - plant.drive.sim.position_m) <= 1e-6  # 0x6064, 1 µm counts
    result = replay(path)
    assert result.max_abs_command_diff == 0.0 and result.consistent
