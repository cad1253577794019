"""Lockstep runs ride through host stalls: a stalled plant loses the controller no frame,
a stalled controller trips no drive watchdog (``rig/sync_clock.py``); the realtime
semantics still fault on the same stalls (each case is run both ways)."""

import time

import pytest

from beamrig.protocol import frames as F
from beamrig.rig.controller import ControllerNode
from beamrig.rig.plant_node import PlantNode
from beamrig.rig.sync_clock import SyncClock
from tests.rig.live import realtime_cfg, rig_cfg

STALL_S = 0.3  #: 15 periods at 50 Hz: far beyond every 20-100 ms wall-clock timeout
STALL_CYCLE = 40  #: well after the drive is enabled (ARMING takes ~10 cycles)


# ------------------------------------------------------------------ the clock itself

def test_sync_clock_counts_periods_and_only_silence_beyond_the_limit():
    clock = SyncClock(stall_s=1.0)
    assert clock.now(100.0) == 0.0  # before the first SYNC
    assert clock.sync(100.0, 0.02) == 0.0
    assert clock.now(100.9) == 0.0  # a pause shorter than the limit: the clock stands still
    assert clock.sync(100.9, 0.02) == pytest.approx(0.02)  # one period, whatever the wall says
    assert clock.sync(100.91, 0.02) == pytest.approx(0.04)
    assert clock.now(102.41) == pytest.approx(0.04 + 0.5)  # silence beyond the limit runs
    assert clock.sync(102.41, 0.02) == pytest.approx(0.04 + 0.5 + 0.02)  # and is kept: monotonic
    assert clock.now(102.5) == pytest.approx(0.56)


def test_watchdog_choice_is_checked():
    cfg = rig_cfg()
    with pytest.raises(ValueError, match="watchdog"):
        PlantNode(cfg, None, mode="realtime", watchdog="cycles")
    with pytest.raises(ValueError, match="watchdog"):
        PlantNode(cfg, None, watchdog="sometimes")


# ------------------------------------------------------------------ stalls in a run

class StallingPlant(PlantNode):
    """Stops serving for STALL_S before it answers SYNC STALL_CYCLE (a descheduled plant)."""

    def _on_sync(self, now, cycle, period_us):
        if cycle == STALL_CYCLE:
            time.sleep(STALL_S)
        super()._on_sync(now, cycle, period_us)


class StallingController(ControllerNode):
    """Stops for STALL_S after it sends command STALL_CYCLE (a descheduled controller)."""

    def _advance(self, phase, cycle):
        if cycle == STALL_CYCLE:
            time.sleep(STALL_S)
        super()._advance(phase, cycle)


def _run(cfg, *, plant=PlantNode, controller=ControllerNode, all_ids=False, **plant_kwargs):
    """``all_ids``: buses without the protocol's filters (a CiA 402 drive's CANopen IDs)."""
    import threading

    from beamrig.protocol.bus import open_bus
    from tests.rig.live import unique_bus

    bus = unique_bus()
    filters = {"filters": None} if all_ids else {}
    with open_bus(bus, **filters) as plant_bus, open_bus(bus, **filters) as control_bus:
        node = plant(cfg, plant_bus, **plant_kwargs)
        thread = threading.Thread(target=node.run, daemon=True)
        thread.start()
        try:
            summary = controller(cfg, control_bus, duration_s=1.5).run().to_json()
        finally:
            node.stop()
            thread.join(5.0)
    return summary, node


def test_a_stalled_lockstep_plant_loses_no_frame():
    summary, plant = _run(rig_cfg(), plant=StallingPlant)
    assert summary["fault"] is None, summary["fault_message"]
    assert summary["frames_lost"] == 0 and summary["sensor_misses"] == 0
    assert summary["lockstep_waits"] >= 1  # the controller did wait for cycle STALL_CYCLE
    assert plant.summary()["drive_state"] == "DISABLED"


@pytest.mark.quiet  # wall-clock timing: runs alone under -n 2 (tests/conftest.py)
def test_the_same_plant_stall_is_a_sensor_timeout_in_realtime_semantics():
    summary, _ = _run(realtime_cfg(), plant=StallingPlant, watchdog="wall")
    assert summary["fault"] == "SENSOR_TIMEOUT"


def test_a_stalled_controller_trips_no_lockstep_drive_watchdog():
    summary, plant = _run(rig_cfg(), controller=StallingController)
    assert summary["fault"] is None, summary["fault_message"]
    assert summary["frames_lost"] == 0
    assert plant.summary()["drive_state"] == "DISABLED"


@pytest.mark.quiet  # wall-clock timing: runs alone under -n 2 (tests/conftest.py)
def test_the_same_controller_stall_trips_the_wall_clock_watchdog():
    summary, plant = _run(realtime_cfg(), controller=StallingController, watchdog="wall")
    assert plant.drive.fault in (F.FaultCode.COMMAND_TIMEOUT, F.FaultCode.SYNC_TIMEOUT)
    assert summary["fault"] == "DRIVE_FAULT"



def test_the_stall_recorder_names_the_stalled_thread_and_what_it_did():
    """``rig.stall_record_ms``: the plant's 0.3 s stall is one record of its serving thread
    (it slept: no CPU, no other thread ran), the controller's one of the loop thread."""
    import gc

    callbacks = list(gc.callbacks)
    cfg = rig_cfg("rig.stall_record_ms=50")
    summary, plant = _run(cfg, plant=StallingPlant)
    assert gc.callbacks == callbacks  # given back when the runs ended
    stalls = [s for s in plant.stall_report() if s["gap_ms"] >= STALL_S * 1e3]
    assert [s["thread"] for s in stalls] == ["plant-serving"], plant.stall_report()
    # it slept: little CPU over the 0.3 s (a busy host may also have preempted it when it woke)
    assert stalls[0]["cause"] in ("blocked or woken late", "preempted") and stalls[0]["cpu_ms"] < 100, stalls
    summary, _ = _run(cfg, controller=StallingController)
    stalls = [s for s in summary["stalls"] if s["gap_ms"] >= STALL_S * 1e3]
    assert [s["thread"] for s in stalls] == ["controller"], summary["stalls"]


def test_no_stall_is_recorded_unless_asked():
    summary, plant = _run(rig_cfg(), plant=StallingPlant)
    assert summary["stalls"] == [] and plant.stall_report() == []


@pytest.mark.quiet  # wall-clock timing: runs alone under -n 2 (tests/conftest.py)
def test_the_plant_says_it_serves_only_after_its_realtime_entry(monkeypatch):
    """``PlantNode.serving`` (what ``beamrig plant`` waits for before "plant: ready", and
    PlantThread before it returns): set after the real-time entry, however long that takes."""
    import threading

    from beamrig.protocol.bus import open_bus
    from beamrig.rig import scheduler
    from beamrig.rig.session import PlantThread
    from tests.rig.live import unique_bus

    entry_s = 0.3
    enter = scheduler.RealtimeScope.enter

    def slow_enter(self):
        time.sleep(entry_s)  # a full collection and mlockall of a large process, exaggerated
        return enter(self)

    monkeypatch.setattr(scheduler.RealtimeScope, "enter", slow_enter)
    with open_bus(unique_bus()) as bus:
        node = PlantNode(rig_cfg(), bus)
        thread = threading.Thread(target=node.run, daemon=True)
        started = time.monotonic()
        thread.start()
        assert not node.serving.is_set()
        assert node.serving.wait(5.0) and time.monotonic() - started >= entry_s
        node.stop()
        thread.join(5.0)
    started = time.monotonic()
    with PlantThread(rig_cfg(), unique_bus()) as plant:
        assert plant.node.serving.is_set() and time.monotonic() - started >= entry_s


#: 4 periods at 50 Hz: beyond both drives' deadlines below (60 ms native, 40 ms CiA 402), within the
#: controller's sensor timeout (5 cycles)
PLANT_STALL_S = 0.08


class SelfStallingPlant(PlantNode):
    """Stops reading the bus for PLANT_STALL_S right after the command of cycle STALL_CYCLE
    (its own process descheduled) while the controller goes on sending: the next frame it
    reads is a SYNC, the command behind it comes after."""

    stalled = False
    _due = False

    def _handle(self, msg, wall_s):
        super()._handle(msg, wall_s)
        cia402 = self.cfg.rig.cia402
        commands = {F.FORCE_COMMAND.can_id, *([0x200 + cia402.node_id] if cia402 is not None else [])}
        self._due = self._cycle >= STALL_CYCLE and msg.arbitration_id in commands and not self.stalled

    def _receive(self, timeout):
        if self._due:
            self._due, self.stalled = False, True
            time.sleep(PLANT_STALL_S)
        return super()._receive(timeout)


@pytest.mark.quiet  # wall-clock timing: runs alone under -n 2 (tests/conftest.py)
@pytest.mark.parametrize("drive", ["beamrig", "cia402"])
def test_a_drive_judges_its_master_by_when_the_frames_came_not_by_its_own_stall(drive):
    """A real drive stamps a frame when it arrives; the simulated one must not blame the
    controller for the time its own process was away (the CiA 402 drive checks its RPDO
    deadline at each SYNC, before the RPDO queued behind it is read)."""
    cfg = realtime_cfg(f"rig.drive={drive}", *(["rig.cia402.command_timeout_ms=40"] if drive == "cia402" else []))
    summary, plant = _run(cfg, plant=SelfStallingPlant, all_ids=True, mode="realtime", watchdog="wall")
    assert plant.stalled
    assert plant.summary()["drive_fault"] == "NONE", plant.event_lines
    assert summary["fault"] is None, summary["fault_message"]


def test_a_frame_is_judged_at_its_bus_timestamp_when_that_is_the_epochs_clock():
    import can

    plant = PlantNode(realtime_cfg(), None, mode="realtime", watchdog="wall")
    offset = time.time() - time.monotonic()
    now = time.monotonic()
    stamped = plant._arrival_s(can.Message(timestamp=time.time() - 0.05), offset)
    assert now - 0.06 < stamped < now - 0.04  # came 50 ms ago: judged then
    # an adapter's own clock (seconds since it powered up) or no stamp: judged now
    assert plant._arrival_s(can.Message(timestamp=12.5), offset) >= now
    assert plant._arrival_s(can.Message(timestamp=0.0), offset) >= now
    # never back: an older stamp after a newer one is judged at the newer time
    later = plant._arrival_s(can.Message(timestamp=time.time() - 0.2), offset)
    assert later >= now
