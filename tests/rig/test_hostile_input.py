"""Hostile and unlucky input on the bus: the loop never dies with the drive enabled (issue 10).

Each test is one case of the README's fault matrix: what arrives, what the rig does.
"""

from __future__ import annotations

import random
import threading
import time

import can
import pytest

from beamrig.protocol import frames as F
from beamrig.protocol.bus import frame_message, open_bus
from beamrig.protocol.codec import Encoder
from beamrig.rig.controller import DUPLICATE_NODE_CYCLES, ControllerNode
from beamrig.rig.recorder import CycleRecorder
from beamrig.rig.events import MAX_EVENTS
from beamrig.rig.plant_node import PlantNode
from tests.rig.live import rig_cfg, run_pair, unique_bus


def _intruder(bus: str, frames, *, every_s: float = 0.01, start_s: float = 0.5):
    """A ``during`` callback: after ``start_s``, send each (id, data) of ``frames`` in turn."""
    def during(node, plant):
        time.sleep(start_s)
        with can.Bus(interface="virtual", channel=bus.partition(":")[2]) as intruder:
            for can_id, data in frames:
                if node.status.phase >= 3:
                    return
                intruder.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
                if every_s:
                    time.sleep(every_s)
    return during


def _drive_safe(plant) -> bool:
    return plant.drive.state != F.DriveState.ENABLED and plant.drive.force_n == 0.0


# ------------------------------------------------------------------ (1) out-of-range enums

def test_emcy_with_an_unknown_severity_is_a_bad_frame_not_a_dead_loop():
    bus = unique_bus()
    bad = [(F.EMCY[F.Node.DRIVE].can_id, bytes([F.FaultCode.OVERCURRENT, 7, 0, 0, 1, 0, 0, 0])),
           (F.EMCY[F.Node.DRIVE].can_id, bytes([200, 1, 0, 0, 1, 0, 0, 0]))] * 20
    summary, node, plant = run_pair(rig_cfg(), duration_s=1.5, bus=bus, during=_intruder(bus, bad))
    assert summary["fault"] is None, summary["fault_message"]
    assert summary["frames_bad"] >= 2
    assert plant.drive.state == F.DriveState.DISABLED


def test_an_exception_in_the_loop_is_an_internal_fault_with_zero_force_and_disable(monkeypatch):
    cfg = rig_cfg()
    calls = {"n": 0}
    original = CycleRecorder.record

    def record(self, *args):
        calls["n"] += 1
        if self.status.phase == 1 and calls["n"] > 40:
            raise ZeroDivisionError("injected")
        original(self, *args)

    monkeypatch.setattr(CycleRecorder, "record", record)
    summary, node, plant = run_pair(cfg, duration_s=5.0)
    assert summary["fault"] == "INTERNAL"
    assert "ZeroDivisionError: injected" in summary["fault_message"]
    assert plant.drive.state == F.DriveState.DISABLED and plant.drive.force_n == 0.0
    assert node.status.phase == 3


def test_an_exception_in_the_plant_makes_its_drive_safe_and_stops_the_controller(monkeypatch):
    cfg = rig_cfg()
    original = PlantNode.step_model

    def advance(self):
        if self.stats.cycles > 40:
            raise RuntimeError("model broke")
        original(self)

    monkeypatch.setattr(PlantNode, "step_model", advance)
    summary, node, plant = run_pair(cfg, duration_s=5.0)
    assert plant.fault == "RuntimeError: model broke"
    assert plant.drive.state == F.DriveState.FAULT and plant.drive.fault == F.FaultCode.INTERNAL
    assert plant.drive.force_n == 0.0
    assert any(e.name == "INTERNAL" for e in plant.events)
    assert summary["fault"] in ("DRIVE_FAULT", "SENSOR_TIMEOUT")


# ------------------------------------------------------------------ (2) receive failures

class _FlakyBus:
    """A bus whose receive raises on demand (python-can's 'could not unpack', ENETDOWN)."""

    def __init__(self, bus: can.BusABC) -> None:
        self.bus = bus
        self.fail_next = 0  #: raise on this many receive calls
        self.fail_always = False

    def send(self, msg, timeout=None):
        self.bus.send(msg, timeout)

    def recv(self, timeout=None):
        if self.fail_always or self.fail_next > 0:
            self.fail_next -= 1
            time.sleep(min(timeout or 0.0, 0.0005))
            raise can.CanOperationError("could not unpack received message")
        return self.bus.recv(timeout)


def _flaky_run(cfg, action, duration_s: float):
    flaky = []
    return run_pair(cfg, duration_s=duration_s, control_bus=lambda bus: flaky.append(_FlakyBus(bus)) or flaky[0],
                    during=lambda node, plant: action(node, flaky[0]))


def test_stray_undecodable_frames_are_counted_and_dropped():
    def strays(node, flaky):
        time.sleep(0.8)
        for _ in range(20):
            flaky.fail_next = 1
            time.sleep(0.05)

    summary, node, plant = _flaky_run(rig_cfg(), strays, 2.0)
    assert summary["fault"] is None, summary["fault_message"]
    assert summary["receive_errors"] >= 10
    assert plant.drive.state == F.DriveState.DISABLED


def test_a_persistently_failing_bus_is_a_fault():
    def dies(node, flaky):
        while node.status.phase != 1:
            time.sleep(0.01)
        time.sleep(0.3)
        flaky.fail_always = True

    summary, node, plant = _flaky_run(rig_cfg(), dies, 10.0)
    assert summary["fault"] == "INTERNAL"
    assert "bus receive failed" in summary["fault_message"]
    assert "could not unpack" in summary["fault_message"]
    # DISABLE may never be confirmed over a failing bus: the controller sends ESTOP (issue 22)
    assert summary["fault_message"].endswith("; ESTOP sent") and summary["estop_sent"] >= 1
    assert plant.drive.fault is F.FaultCode.EMERGENCY_STOP
    assert _drive_safe(plant)
    assert node.stats.count < 10.0 * 50


@pytest.mark.quiet  # wall-clock timing: runs alone under -n 2 (tests/conftest.py)
def test_a_stray_udp_datagram_does_not_fault_a_two_node_run():
    """The issue's case on the real transport: not msgpack on the udp_multicast group."""
    bus = f"udp_multicast:{random.randrange(20000, 60000)}"

    def stray(node, plant):
        time.sleep(0.8)
        with open_bus(bus) as intruder:
            for _ in range(5):
                intruder._multicast.send(b"\xc1 not msgpack", None)  # python-can's raw send
                time.sleep(0.05)

    summary, node, plant = run_pair(rig_cfg(), duration_s=1.5, bus=bus, during=stray)
    assert summary["fault"] is None, summary["fault_message"]
    assert summary["receive_errors"] >= 1
    assert plant.receive_errors >= 1


# ------------------------------------------------------------------ (3) a second responder

@pytest.mark.parametrize("twin_sets", [[], ["initial.shape_amplitude=0.5"]], ids=["same", "conflicting"])
def test_a_twin_plant_is_a_duplicate_node_fault(twin_sets):
    cfg = rig_cfg()
    bus = unique_bus()
    with open_bus(bus) as twin_bus:
        twin = PlantNode(rig_cfg(*twin_sets), twin_bus)
        thread = threading.Thread(target=twin.run, daemon=True)
        thread.start()
        try:
            summary, node, plant = run_pair(cfg, duration_s=5.0, bus=bus)
        finally:
            twin.stop()
            thread.join(5)
    assert summary["fault"] == "DUPLICATE_NODE", summary["fault_message"]
    assert summary["duplicate_frames"] >= DUPLICATE_NODE_CYCLES
    warnings = [e for e in node.events if e.name == "DUPLICATE_FRAMES"]
    assert warnings and warnings[0].t <= node.fault.t
    if twin_sets:
        assert any("different" in e.message for e in warnings)
    assert _drive_safe(plant) and _drive_safe(twin)


# ------------------------------------------------------------------ (4) event floods

def test_an_emcy_flood_makes_a_bounded_number_of_events():
    bus = unique_bus()
    emcy = Encoder(F.Node.DRIVE).encode_emcy(F.FaultCode.OVERTEMPERATURE, F.Severity.WARNING, 1, 0)
    flood = [(F.EMCY[F.Node.DRIVE].can_id, emcy)] * 3000  # ≈ 2 k/s, the flood
    summary, node, plant = run_pair(rig_cfg(), duration_s=1.5, bus=bus,
                                    during=_intruder(bus, flood, every_s=0.0003, start_s=0.3))
    assert summary["fault"] is None, summary["fault_message"]
    counts = summary["event_counts"]
    assert counts["EMCY"] >= 500
    emcys = [e for e in node.events if e.name == "EMCY"]
    assert 1 <= len(emcys) <= 5  # one per second at most, and the closing tally
    assert "more" in emcys[-1].message
    assert len(node.events) < MAX_EVENTS


# ------------------------------------------------------------------ (6) the SYNC period

def _sync(encoder: Encoder, cycle: int, period_us: int) -> can.Message:
    return frame_message(F.SYNC.can_id, encoder.encode_sync(cycle, period_us))


def test_a_lockstep_plant_steps_the_sync_period():
    with open_bus(unique_bus()) as bus:
        plant = PlantNode(rig_cfg("rig.rate_hz=1000"), bus)
        controller = Encoder(F.Node.CONTROLLER)
        for cycle in range(1, 4):
            plant._handle(_sync(controller, cycle, 20_000), time.monotonic())
    assert plant.cfg.rig.rate_hz == 50 and plant.period_us == 20_000
    assert plant.stats.cycles == 2
    assert plant.drive.state == F.DriveState.DISABLED
    assert [e.name for e in plant.events] == ["PERIOD"]


def test_a_sync_period_change_after_the_first_step_is_refused():
    with open_bus(unique_bus()) as bus:
        plant = PlantNode(rig_cfg(), bus)
        controller = Encoder(F.Node.CONTROLLER)
        for cycle in (1, 2):
            plant._handle(_sync(controller, cycle, 20_000), time.monotonic())
        plant._handle(_sync(controller, 3, 10_000), time.monotonic())
    assert plant.drive.state == F.DriveState.FAULT and plant.drive.fault == F.FaultCode.PERIOD_MISMATCH
    assert plant.stats.cycles == 1  # the mismatching SYNC did not step the model
    (event,) = [e for e in plant.events if e.name == "PERIOD_MISMATCH"]
    assert "10000 us (100 Hz)" in event.message and "20000 us (50 Hz)" in event.message


# ------------------------------------------------------------------ (15) arming bounded by --duration

@pytest.mark.quiet  # wall-clock timing: runs alone under -n 2 (tests/conftest.py)
def test_without_a_peer_the_run_ends_within_its_duration():
    with open_bus(unique_bus()) as bus:
        node = ControllerNode(rig_cfg(), bus, duration_s=0.8)
        summary = node.run().to_json()
    assert summary["fault"] == "ENABLE_REJECTED"
    assert "within 0.8 s" in summary["fault_message"]
    assert summary["cycles"] <= 0.8 * 50 + 25


def test_control_exits_1_on_an_internal_error_with_the_cause_in_a_closed_log(tmp_path, monkeypatch, capsys):
    import json

    from beamrig.cli.main import main
    from beamrig.log.reader import read_log
    from tests.rig.live import RIG_CONFIG

    original = CycleRecorder.record
    running = {"cycles": 0}

    def record(self, *args):
        running["cycles"] += self.status.phase == 1
        if running["cycles"] > 20:
            raise KeyError("injected")
        original(self, *args)

    monkeypatch.setattr(CycleRecorder, "record", record)
    bus, log = unique_bus(), tmp_path / "run.mcap"
    with open_bus(bus) as plant_bus:
        plant = PlantNode(rig_cfg(), plant_bus)
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        try:
            rc = main(["control", "--bus", bus, "--config", str(RIG_CONFIG), "--set", "rig.rate_hz=50",
                       "--set", "rig.collect_window=0.9", "--duration", "5", "--log", str(log), "--json"])
        finally:
            plant.stop()
            thread.join(5)
    assert rc == 1
    summary = json.loads(capsys.readouterr().out)
    assert summary["fault"] == "INTERNAL" and "KeyError" in summary["fault_message"]
    contents = read_log(log)
    assert contents.clean
    assert [e for e in contents.events if e.name == "INTERNAL" and "KeyError: 'injected'" in e.message]
    assert _drive_safe(plant)


# ------------------------------------------------------------------ (5) no orphan plant

def _children_of(pid: int) -> list[int]:
    """Live (non-zombie) processes started with BEAMRIG_PARENT_PID=pid (the demo's plant)."""
    from pathlib import Path

    from beamrig.rig.lifeline import PARENT_PID_ENV

    tag = f"{PARENT_PID_ENV}={pid}".encode()
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            if tag in (proc / "environ").read_bytes().split(b"\0") and \
                    "\nState:\tZ" not in (proc / "status").read_text():
                found.append(int(proc.name))
        except OSError:
            continue
    return found


def _wait_gone(pid: int, timeout_s: float = 15.0) -> list[int]:
    t_end = time.monotonic() + timeout_s
    while (left := _children_of(pid)) and time.monotonic() < t_end:
        time.sleep(0.1)
    return left


@pytest.mark.slow
@pytest.mark.parametrize("signum, after", [("SIGKILL", "running"), ("SIGTERM", 1.0)])
def test_the_demo_leaves_no_plant_behind(tmp_path, signum, after):
    import signal
    import subprocess
    import sys

    demo = subprocess.Popen([sys.executable, "-m", "beamrig", "demo", "--rate", "50", "--duration", "30",
                             "--log", str(tmp_path / "demo.mcap")],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        if after == "running":
            for line in demo.stdout:
                if line.startswith("demo: simulated plant running"):
                    break
            assert _children_of(demo.pid), "the plant should be running"
        else:
            time.sleep(after)
        demo.send_signal(getattr(signal, signum))
        demo.wait(30)
        assert _wait_gone(demo.pid) == []
    finally:
        demo.kill()
        demo.wait()


# ------------------------------------------------------------------ protocol obligations (PROTOCOL.md §8)

def test_a_saturated_sensor_is_a_travel_limit_event():
    with open_bus(unique_bus()) as bus:
        node = ControllerNode(rig_cfg(), bus)
        sensor = Encoder(F.Node.TIP_SENSOR)
        node.intake.dispatch(frame_message(F.TIP_SENSOR.can_id, sensor.encode_tip_sensor(9.0, 0.0, 0)))
        node._supervise()  # the intake latches the flag; the supervisor stops the run
    assert node.fault.name == "TRAVEL_LIMIT"
    assert "tip_displacement_saturated" in node.fault.message
    assert node.status.phase is not None and node.status.phase == 2


def test_an_enable_that_is_never_confirmed_ends_after_the_retries(monkeypatch):
    from beamrig.protocol.drive import DriveStateMachine

    monkeypatch.setattr(DriveStateMachine, "_enable", lambda self, now_s: None)
    summary, node, plant = run_pair(rig_cfg(), duration_s=5.0)
    assert summary["fault"] == "ENABLE_REJECTED"
    assert f"after {F.CONTROL_RETRY_CYCLES} requests" in summary["fault_message"]
    assert plant.drive.state == F.DriveState.DISABLED


# ------------------------------------------------------------------ the other stops of the fault matrix

def test_an_estop_frame_stops_the_run_and_faults_the_drive():
    bus = unique_bus()
    estop = [(F.ESTOP.can_id, b"\x09")]  # wrong DLC: acted on by ID alone
    summary, node, plant = run_pair(rig_cfg(), duration_s=5.0, bus=bus,
                                    during=_intruder(bus, estop, start_s=1.0))
    assert summary["fault"] == "EMERGENCY_STOP"
    assert plant.drive.state == F.DriveState.FAULT and plant.drive.fault == F.FaultCode.EMERGENCY_STOP
    assert plant.drive.force_n == 0.0


def test_a_non_finite_estimate_stops_the_run(monkeypatch):
    from beamrig.rig.control_step import ControlStep

    calls = {"n": 0}

    def finite(self):
        calls["n"] += 1
        return calls["n"] < 60

    monkeypatch.setattr(ControlStep, "finite", property(finite))
    summary, node, plant = run_pair(rig_cfg(), duration_s=5.0)
    assert summary["fault"] == "NON_FINITE_STATE"
    assert plant.drive.state == F.DriveState.DISABLED and plant.drive.force_n == 0.0


def test_the_controller_stops_at_its_own_travel_limit():
    # the plant's stage has the same limit (about its own zero: rig.reference absolute makes the
    # controller's the same); the controller checks the encoder before the status
    summary, node, plant = run_pair(rig_cfg("rig.travel_limit=0.004", "rig.reference=absolute"), duration_s=5.0)
    assert summary["fault"] == "TRAVEL_LIMIT" and "beyond the travel limit" in summary["fault_message"]
    assert _drive_safe(plant)


@pytest.mark.slow
def test_ctrl_c_in_the_demo_disables_the_drive_before_the_plant_stops(tmp_path):
    """A terminal's Ctrl-C goes to the whole foreground process group: the plant must not
    stop before the controller's DISABLE (the summary said ENABLED)."""
    import json
    import os
    import signal
    import subprocess
    import sys

    demo = subprocess.Popen([sys.executable, "-m", "beamrig", "demo", "--rate", "50", "--duration", "30",
                             "--set", "rig.max_missed_fraction=0.5",  # not a timing test
                             "--log", str(tmp_path / "demo.mcap"), "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # a process group of its own, as in a shell
    try:
        for line in demo.stderr:
            if line.startswith("control: "):  # the loop starts (a Ctrl-C before interrupts the start-up)
                break
        time.sleep(2.0)
        os.killpg(demo.pid, signal.SIGINT)
        out, _ = demo.communicate(timeout=60)
    finally:
        demo.kill()
        demo.wait()
    assert demo.returncode == 0
    summary = json.loads(out)
    assert summary["fault"] is None
    assert summary["plant"]["drive_state"] == "DISABLED"
    assert summary["plant"]["drive_state_at_stop"] == "DISABLED"  # the controller's DISABLE, not the plant's
    assert any("STOP" in e for e in summary["events"])
