"""(b) two processes on udp_multicast, (c) every fault ends safe, (d) Ctrl-C leaves a complete log."""

from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
import threading
import time

import can
import pytest

from beamrig.log.reader import read_log
from beamrig.protocol import frames as F
from beamrig.protocol.bus import open_bus
from beamrig.rig.faults import FaultPlan
from beamrig.rig.plant_node import PlantNode
from beamrig.rig.sync_clock import LOCKSTEP_STALL_S
from tests.rig.live import RIG_CONFIG, StallMeter, realtime_cfg, rig_cfg, run_pair

pytestmark = pytest.mark.quiet  # wall-clock timing: runs alone under the default run's -n 2 (tests/conftest.py)

#: not timing tests: a busy host's few overruns would make the verdict (rig/verdict.py) degraded
RIG_SETS = ["--set", "rig.rate_hz=50", "--set", "rig.collect_window=0.9", "--set", "rig.max_missed_fraction=0.5"]


def udp_bus() -> str:
    return f"udp_multicast:{random.randrange(20000, 60000)}"


def beamrig(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "beamrig", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def wait_for_line(stream, prefix: str, timeout_s: float = 120.0) -> None:
    box = {}

    def read():
        for line in stream:
            if line.startswith(prefix):
                box["line"] = line
                return

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout_s)
    assert "line" in box, f"no line starting with {prefix!r}"


def wait_for_drive_enabled(bus_obj, timeout_s: float = 120.0) -> None:
    """Until a DRIVE_STATUS on ``bus_obj`` reports ENABLED."""
    from beamrig.protocol.codec import Decoder

    decoder = Decoder()
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        msg = bus_obj.recv(0.1)
        if msg is not None and msg.arbitration_id == F.DRIVE_STATUS.can_id:
            _, values, _ = decoder.decode(msg.arbitration_id, msg.data)
            if values is not None and values[0] is F.DriveState.ENABLED:
                return
    raise AssertionError(f"the drive was not enabled within {timeout_s:g} s")


def plant_in_thread(cfg, bus: str, **kwargs):
    bus_obj = open_bus(bus)
    plant = PlantNode(cfg, bus_obj, **kwargs)
    thread = threading.Thread(target=plant.run, daemon=True)
    thread.start()
    return plant, thread, bus_obj


# ------------------------------------------------------------------ (b)

@pytest.mark.slow
def test_two_processes_on_udp_multicast_settle(tmp_path):
    bus = udp_bus()
    plant = beamrig("plant", "--bus", bus, "--config", str(RIG_CONFIG), *RIG_SETS, "--json")
    try:
        wait_for_line(plant.stderr, "plant: ready")
        control = subprocess.run(
            [sys.executable, "-m", "beamrig", "control", "--bus", bus, "--config", str(RIG_CONFIG),
             *RIG_SETS, "--lockstep", "--duration", "10", "--log", str(tmp_path / "run.mcap"), "--json"],
            capture_output=True, text=True, timeout=120)
    finally:
        plant.send_signal(signal.SIGTERM)
        out, _ = plant.communicate(timeout=30)
    assert control.returncode == 0, control.stdout + control.stderr
    summary = json.loads(control.stdout)
    assert summary["fault"] is None
    plant_summary = json.loads(out)
    assert plant_summary["drive_state"] == "DISABLED"
    # the beam settles: the norm drops to < 2 % of its start within the run
    assert plant_summary["final_l2_norm"] < 0.02 * plant_summary["initial_l2_norm"]
    assert plant_summary["settling_time_s"] is not None and plant_summary["settling_time_s"] < 10
    assert read_log(tmp_path / "run.mcap").clean


# ------------------------------------------------------------------ (c) in-process faults

def test_sensor_dropout_is_a_sensor_timeout_and_the_drive_ends_disabled():
    cfg = rig_cfg()
    summary, node, plant = run_pair(cfg, duration_s=5.0,
                                    plant_kwargs={"faults": FaultPlan(silent_after_s=1.0)})
    assert summary["fault"] == "SENSOR_TIMEOUT"
    assert "no valid tip-sensor and encoder frames" in summary["fault_message"]
    assert plant.drive.state != F.DriveState.ENABLED and plant.drive.force_n == 0.0
    assert node.stats.count < 5.0 * 50  # stopped early


def test_replies_a_cycle_late_are_late_samples_not_a_sensor_timeout():
    """Half the plant's replies come 1.3 periods after their SYNC (a host that slows the
    plant): each is a usable sample one cycle old (PROTOCOL.md §8), so no timeout counts, and
    the verdict names the late samples.  Before the timeouts counted sample ages, five such
    cycles in a row (p = 0.24 each) were a SENSOR_TIMEOUT or a status timeout."""
    from beamrig.rig.verdict import judge

    cfg = realtime_cfg()
    summary, node, plant = run_pair(cfg, duration_s=4.0,
                                    plant_kwargs={"faults": FaultPlan(delay=0.5, delay_s=1.3 / 50, seed=3)})
    assert summary["fault"] is None, summary["fault_message"]
    assert summary["held_samples"] > 0.4 * summary["cycles"]
    reasons = judge(summary, cfg.rig.max_missed_fraction).reasons
    assert any("cycles ran on a held sample, their tip and encoder replies late or lost" in r
               for r in reasons), reasons


def test_corrupted_repeated_and_foreign_frames_are_rejected_and_the_run_completes():
    cfg = rig_cfg()

    def foreign_traffic(node, plant):
        with can.Bus(interface="virtual", channel=bus) as intruder:
            for _ in range(200):
                # an unknown ID, a protocol ID with a wrong DLC, and a masquerading TIP_SENSOR
                intruder.send(can.Message(arbitration_id=0x555, data=b"\x01\x02", is_extended_id=False))
                intruder.send(can.Message(arbitration_id=F.TIP_SENSOR.can_id, data=b"\x00" * 5,
                                          is_extended_id=False))
                intruder.send(can.Message(arbitration_id=F.TIP_SENSOR.can_id, data=bytes(8),
                                          is_extended_id=False))
                time.sleep(0.01)

    from tests.rig.live import unique_bus
    bus = unique_bus()
    summary, node, plant = run_pair(cfg, duration_s=3.0, bus=bus, during=foreign_traffic,
                                    plant_kwargs={"faults": FaultPlan(corrupt=0.05, duplicate=0.05,
                                                                      seed=7)})
    assert summary["fault"] is None, summary["fault_message"]
    injected = plant.sender.counts
    assert injected["corrupted"] > 10 and injected["duplicated"] > 10
    assert summary["frames_bad"] >= injected["corrupted"]  # every corrupted frame caught
    assert summary["e2e_repeated"] >= 1
    assert plant.drive.state == F.DriveState.DISABLED


def test_drive_fault_stops_the_controller():
    controller_cfg = rig_cfg()
    plant_cfg = rig_cfg("rig.travel_limit=0.004")  # the stage's own limit is tighter
    bus = udp_bus().replace("udp_multicast", "virtual")
    plant, thread, plant_bus = plant_in_thread(plant_cfg, bus)
    try:
        with open_bus(bus) as control_bus:
            from beamrig.rig.controller import ControllerNode
            node = ControllerNode(controller_cfg, control_bus, duration_s=5.0)
            summary = node.run().to_json()
    finally:
        plant.stop()
        thread.join(5)
        plant_bus.shutdown()
    assert summary["fault"] == "DRIVE_FAULT"
    assert "TRAVEL_LIMIT" in summary["fault_message"]
    assert plant.drive.state == F.DriveState.FAULT and plant.drive.force_n == 0.0


# ------------------------------------------------------------------ (c) killed processes

@pytest.mark.slow
def test_plant_killed_mid_run_is_a_sensor_timeout(tmp_path):
    bus = udp_bus()
    plant = beamrig("plant", "--bus", bus, "--config", str(RIG_CONFIG), *RIG_SETS)
    wait_for_line(plant.stderr, "plant: ready")
    with open_bus(bus) as watch:  # a loaded host may take long to start the controller: wait for it
        control = beamrig("control", "--bus", bus, "--config", str(RIG_CONFIG), *RIG_SETS,
                          "--lockstep", "--duration", "20", "--json", "--log", str(tmp_path / "run.mcap"))
        wait_for_drive_enabled(watch)
    time.sleep(1.0)
    plant.kill()
    plant.wait()
    out, err = control.communicate(timeout=60)
    assert control.returncode == 1, err
    summary = json.loads(out)
    # The plant node is the tip sensor *and* the drive, and both time out after 5 cycles:
    # killed between its sensor frames and its status frame, the status goes stale one
    # cycle earlier and the drive's silence is reported first. Either is the right stop.
    assert summary["fault"] in ("SENSOR_TIMEOUT", "DRIVE_FAULT"), summary["fault_message"]
    if summary["fault"] == "DRIVE_FAULT":
        assert "no drive status" in summary["fault_message"]
    contents = read_log(tmp_path / "run.mcap")
    assert contents.clean and any(e.name == summary["fault"] for e in contents.events)


def _kill_controller_and_time_the_drive(plant_cfg, control_args: list[str], meter, **plant_kwargs):
    """Run ``beamrig control`` against a plant thread, SIGKILL it once the drive is enabled;
    return (plant, seconds until the drive left ENABLED)."""
    bus = udp_bus()
    plant, thread, plant_bus = plant_in_thread(plant_cfg, bus, **plant_kwargs)
    try:
        control = beamrig("control", "--bus", bus, "--config", str(RIG_CONFIG), *RIG_SETS,
                          "--duration", "30", *control_args)
        t_end = time.monotonic() + 60
        while plant.drive.state != F.DriveState.ENABLED and time.monotonic() < t_end:
            time.sleep(0.01)
        if plant.drive.state != F.DriveState.ENABLED:
            meter.skip_if_stalled(0.02, "the realtime run faulted before the kill")
        assert plant.drive.state == F.DriveState.ENABLED
        time.sleep(1.0)
        control.kill()
        t_kill = time.monotonic()
        while plant.drive.state == F.DriveState.ENABLED and time.monotonic() - t_kill < 10:
            time.sleep(0.001)
        reaction = time.monotonic() - t_kill
        control.wait()
    finally:
        plant.stop()
        thread.join(5)
        plant_bus.shutdown()
    # SYNC and commands stop together; whichever watchdog expires first names the fault
    assert plant.drive.state == F.DriveState.FAULT
    assert plant.drive.fault in (F.FaultCode.COMMAND_TIMEOUT, F.FaultCode.SYNC_TIMEOUT)
    assert plant.drive.force_n == 0.0
    return plant, reaction


@pytest.mark.slow
def test_controller_killed_mid_run_drive_goes_safe_within_its_timeout():
    """The wall-clock watchdog (realtime mode): 0 N within max(3 T, 20 ms) of the last
    command.  Meant to fail on a host stall, so a measured stall skips it."""
    timeout = F.timeout_s(F.COMMAND_TIMEOUT_CYCLES, 1 / 50)
    with StallMeter() as meter:
        _, reaction = _kill_controller_and_time_the_drive(realtime_cfg(), [], meter, mode="realtime")
        if reaction >= timeout + 0.1:
            meter.skip_if_stalled(0.05, f"drive went safe after {reaction * 1e3:.0f} ms")
    assert reaction < timeout + 0.1, f"drive went safe after {reaction * 1e3:.0f} ms"


@pytest.mark.slow
def test_a_lockstep_drive_rides_through_a_silence_up_to_the_stall_limit_then_faults():
    """The lockstep plant's watchdog counts SYNC cycles: a silent bus is a stalled controller
    for LOCKSTEP_STALL_S, a dead one after that plus the timeout."""
    timeout = F.timeout_s(F.COMMAND_TIMEOUT_CYCLES, 1 / 50)
    with StallMeter() as meter:
        _, reaction = _kill_controller_and_time_the_drive(rig_cfg(), ["--lockstep"], meter)
        assert reaction > LOCKSTEP_STALL_S  # a stall shorter than the limit is no fault
        if reaction >= LOCKSTEP_STALL_S + timeout + 0.1:
            meter.skip_if_stalled(0.05, f"drive went safe after {reaction * 1e3:.0f} ms")
    assert reaction < LOCKSTEP_STALL_S + timeout + 0.1, f"drive went safe after {reaction * 1e3:.0f} ms"


# ------------------------------------------------------------------ (d)

@pytest.mark.slow
def test_ctrl_c_stops_safely_and_leaves_a_complete_log(tmp_path):
    cfg = rig_cfg()
    bus = udp_bus()
    plant, thread, plant_bus = plant_in_thread(cfg, bus)
    log = tmp_path / "run.mcap"
    try:
        control = beamrig("control", "--bus", bus, "--config", str(RIG_CONFIG), *RIG_SETS,
                          "--lockstep", "--duration", "60", "--log", str(log), "--json")
        t_end = time.monotonic() + 60
        while plant.drive.state != F.DriveState.ENABLED and time.monotonic() < t_end:
            time.sleep(0.01)
        time.sleep(1.0)
        control.send_signal(signal.SIGINT)
        out, err = control.communicate(timeout=30)
    finally:
        plant.stop()
        thread.join(5)
        plant_bus.shutdown()
    assert control.returncode == 0, err
    summary = json.loads(out)
    assert summary["fault"] is None
    assert any("STOP" in line for line in summary["events"])
    assert plant.drive.state == F.DriveState.DISABLED and plant.drive.force_n == 0.0
    contents = read_log(log)
    assert contents.clean and contents.close_reason is not None
    assert len(contents.steps) == summary["cycles"]
    assert contents.steps.data["u_n"][-1] == 0.0  # the last command sent was zero force
