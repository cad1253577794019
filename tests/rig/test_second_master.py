"""One master per bus (issue 28, item 1): two controllers on one plant are caught."""

from __future__ import annotations

import threading

import pytest

from beamrig.protocol import frames as F
from beamrig.protocol.bus import open_bus
from beamrig.rig.controller import ControllerNode
from beamrig.rig.masters import ADOPT_AFTER, StreamWatch
from beamrig.rig.plant_node import PlantNode
from tests.rig.live import realtime_cfg, rig_cfg, unique_bus


def _two_controllers(cfg, plant_mode: str, *, duration_s: float = 3.0, plant_cfg=None):
    """One plant (thread), two controllers (threads) on one virtual bus; both summaries."""
    bus = unique_bus()
    with open_bus(bus) as plant_bus, open_bus(bus) as bus_a, open_bus(bus) as bus_b:
        plant = PlantNode(plant_cfg or cfg, plant_bus, mode=plant_mode)
        nodes = [ControllerNode(cfg, b, duration_s=duration_s) for b in (bus_a, bus_b)]
        summaries: list[dict | None] = [None, None]

        def run(i):
            summaries[i] = nodes[i].run()

        threads = [threading.Thread(target=plant.run, daemon=True)]
        threads += [threading.Thread(target=run, args=(i,), daemon=True) for i in (0, 1)]
        for t in threads:
            t.start()
        for t in threads[1:]:
            t.join(60)
        plant.stop()
        threads[0].join(5)
    return summaries, nodes, plant


@pytest.mark.parametrize("plant_mode", ["lockstep", "realtime"])
def test_two_controllers_on_one_plant_fault_its_drive_as_a_second_master(plant_mode):
    cfg = rig_cfg() if plant_mode == "lockstep" else realtime_cfg()
    summaries, nodes, plant = _two_controllers(cfg, plant_mode)
    names = [e.name for e in plant.events]
    assert "SECOND_MASTER" in names, names  # nobody named a second master
    assert plant.drive.fault == F.FaultCode.SECOND_MASTER and plant.drive.force_n == 0.0
    for summary in summaries:  # neither run is "ok"
        assert summary["fault"] is not None
    if plant_mode == "lockstep":  # it stepped twice per period (1029 steps in 5 s at 100 Hz)
        assert plant.stats.cycles <= max(s["cycles"] for s in summaries) + 1


def test_a_restarted_master_is_followed_not_a_second_one():
    watch = StreamWatch(32)
    for cycle in range(1, 200):
        watch.feed(cycle)
    for cycle in range(1, 40):  # the next run counts from 1 again
        watch.feed(cycle)
        assert not watch.second
    assert watch.last == 39 and watch.foreign == ADOPT_AFTER  # the frames before it was adopted


def test_lost_and_duplicated_frames_are_one_master():
    watch = StreamWatch(16)
    counters = [c for c in range(0, 300) if c % 7]  # every seventh lost
    counters[50:50] = [counters[49]]  # one duplicated
    counters[150:150] = [counters[149]]
    for c in counters:
        watch.feed(c % (1 << 16))
        assert not watch.second
