"""Issue 22: ``rig.cia402.homing_method`` runs the drive's homing (0x6098, 0x6060 = 6) before CST.

The simulated stage powers up 60 mm off encoder zero (``plant.encoder_offset_m``); with
``rig.reference: absolute`` and a 50 mm travel limit (the paper's run swings the base 30 mm)
the controller refuses to enable — unless the drive homes first (method 37: the current
position is home, 0x6064 reads 0).
"""

from __future__ import annotations

from beamrig.protocol import frames as F
from tests.cia402.helpers import run_loop
from tests.rig.live import rig_cfg

SETS = ("rig.drive=cia402", "plant={encoder_offset_m: 0.06}", "rig.reference=absolute", "rig.travel_limit=0.05")


def test_without_homing_the_offset_is_a_refused_enable():
    summary, node, plant, _ = run_loop(rig_cfg(*SETS), duration_s=1.0)
    assert summary["fault"] == "TRAVEL_LIMIT" and summary["running_cycles"] == 0, summary["fault_message"]
    assert "+0.060000 m from W_ref" in summary["fault_message"]


def test_homing_first_makes_the_stage_read_zero_and_the_run_enables():
    summary, node, plant, _ = run_loop(rig_cfg(*SETS, "rig.cia402.homing_method=37"), duration_s=1.0)
    assert summary["fault"] is None and summary["running_cycles"] > 0, summary["fault_message"]
    drive = [e.message for e in node.events if e.name == "DRIVE"]
    assert drive and "homed (0x6098 method 37)" in drive[0]
    assert abs(plant.drive.sim.home_m - 0.06) < 1e-6


def test_a_method_the_drive_refuses_names_the_key():
    summary, node, plant, _ = run_loop(rig_cfg(*SETS, "rig.cia402.homing_method=1"), duration_s=1.0)
    assert summary["fault"] == "DRIVE_FAULT"
    assert "rig.cia402.homing_method" in summary["fault_message"] and "0x6098 = 1" in summary["fault_message"]
    assert plant.drive.state is not F.DriveState.ENABLED
