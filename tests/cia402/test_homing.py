"""Issue 22: ``rig.cia402.homing_method`` runs the drive's homing (0x6098, 0x6060 = 6) before CST.

The simulated stage powers up 60 mm off encoder zero (``plant.encoder_offset_m``); with
``rig.reference: absolute`` and a 50 mm travel limit (the paper's run swings the base 30 mm)
the controller refuses to enable — unless the drive homes first (method 37: the current
position is home, 0x6064 reads 0).
"""

from __future__ import annotations

import canopen
import pytest

from beamrig.cia402 import master
from beamrig.cia402 import objects as O
from beamrig.cia402.state import CW_SHUTDOWN, State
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


def _capture_at_finish(node, plant, seen: dict) -> None:
    """The simulated drive's 402 state when the controller's loop ends (before the plant's
    own stop powers the drive off)."""
    finish = node.drive.finish

    def finished():
        seen["state"] = plant.drive.sim.state
        finish()

    node.drive.finish = finished


def test_homing_runs_only_after_the_force_limit_and_the_lost_controller_reaction():
    writes: list[int] = []

    def before(node, plant):
        plant.drive.sim.node.add_write_callback(lambda index, subindex, od, data: writes.append(index))

    summary, *_ = run_loop(rig_cfg(*SETS, "rig.cia402.homing_method=37"), duration_s=0.5, before=before)
    assert summary["fault"] is None, summary["fault_message"]
    first_homing = min(writes.index(O.HOMING_METHOD), writes.index(O.MODES_OF_OPERATION))
    assert writes.index(O.MAX_TORQUE) < first_homing and writes.index(O.ABORT_CONNECTION) < first_homing, writes


def test_a_stop_request_while_homing_aborts_it_and_leaves_the_drive_disabled():
    seen: dict = {}

    def before(node, plant):
        sim = plant.drive.sim
        sim.homing_progress_reads = 10**9  # a homing run that does not end by itself

        def on_write(index, subindex, od, data):
            if index == O.CONTROLWORD and int.from_bytes(data, "little") & O.HOMING_START:
                node.stop()  # Ctrl-C while the stage homes

        sim.node.add_write_callback(on_write)
        _capture_at_finish(node, plant, seen)

    summary, node, plant, _ = run_loop(rig_cfg(*SETS, "rig.cia402.homing_method=37"), duration_s=1.0,
                                       before=before)
    assert summary["fault"] is None and summary["running_cycles"] == 0, summary["fault_message"]
    stops = [e.message for e in node.events if e.name == "STOP"]
    assert stops and "homing (method 37) aborted by a stop request" in stops[0], stops
    assert seen["state"] is State.SWITCH_ON_DISABLED and plant.drive.sim.homings == 0


def test_a_stale_homing_attained_bit_is_not_a_home(monkeypatch):
    monkeypatch.setattr(master, "HOMING_TIMEOUT_S", 0.5)
    seen: dict = {}

    def before(node, plant):
        sim = plant.drive.sim
        sim.homing_stale_attained = sim.homing_start_ignored = True  # attained from before; no homing
        _capture_at_finish(node, plant, seen)

    summary, node, plant, _ = run_loop(rig_cfg(*SETS, "rig.cia402.homing_method=37"), duration_s=1.0,
                                       before=before)
    assert summary["fault"] == "DRIVE_FAULT", summary["fault_message"]
    assert "set before the start and never seen clear" in summary["fault_message"]
    assert seen["state"] is State.SWITCH_ON_DISABLED and plant.drive.sim.home_m == 0.0


def test_a_stale_attained_bit_then_a_homing_in_progress_is_a_home():
    def before(node, plant):
        sim = plant.drive.sim
        sim.homing_stale_attained, sim.homing_progress_reads = True, 5

    summary, node, plant, _ = run_loop(rig_cfg(*SETS, "rig.cia402.homing_method=37"), duration_s=0.5,
                                       before=before)
    assert summary["fault"] is None and summary["running_cycles"] > 0, summary["fault_message"]
    assert plant.drive.sim.homings == 1 and abs(plant.drive.sim.home_m - 0.06) < 1e-6


def test_a_failed_sdo_after_homing_leaves_the_drive_disabled():
    seen: dict = {}

    def before(node, plant):
        sim = plant.drive.sim

        def refuse(index, subindex, od, data):  # the drive refuses the shutdown that ends the homing
            if index == O.CONTROLWORD and sim.homings and int.from_bytes(data, "little") == CW_SHUTDOWN:
                raise canopen.sdo.SdoAbortedError(0x08000020)

        sim.node._write_callbacks.insert(0, refuse)  # before the drive acts on the write
        _capture_at_finish(node, plant, seen)

    summary, node, plant, _ = run_loop(rig_cfg(*SETS, "rig.cia402.homing_method=37"), duration_s=1.0,
                                       before=before)
    assert summary["fault"] == "DRIVE_FAULT" and "0x6040" in summary["fault_message"], summary["fault_message"]
    assert seen["state"] is State.SWITCH_ON_DISABLED


def test_a_keyboard_interrupt_while_homing_leaves_the_drive_disabled(monkeypatch):
    """Where configure runs on the main thread (here run_loop's), Ctrl-C is a KeyboardInterrupt
    inside the homing's wait: it propagates, and the finally has disabled the drive first."""
    import threading
    import time

    real_sleep = time.sleep
    seen: dict = {}

    def before(node, plant):
        sim = plant.drive.sim
        sim.homing_progress_reads = 10**9
        stop = plant.stop

        def stopping():  # the plant's own stop powers the drive off: look before it
            seen.setdefault("state", sim.state)
            stop()

        plant.stop = stopping

        def sleep(seconds):
            if threading.current_thread() is threading.main_thread() and sim._homing_left is not None:
                raise KeyboardInterrupt
            real_sleep(seconds)

        monkeypatch.setattr(time, "sleep", sleep)

    with pytest.raises(KeyboardInterrupt):
        run_loop(rig_cfg(*SETS, "rig.cia402.homing_method=37"), duration_s=1.0, before=before)
    assert seen["state"] is State.SWITCH_ON_DISABLED
