"""Helpers to run the controller against the simulated plant inside a test."""

from __future__ import annotations

import itertools
import os
import threading

from beamrig import config
from beamrig.protocol.bus import open_bus
from beamrig.rig.controller import ControllerNode
from beamrig.rig.plant_node import PlantNode
from tests.conftest import CONFIGS

_ids = itertools.count()
RIG_CONFIG = CONFIGS / "paper-observer.yaml"


def unique_bus() -> str:
    return f"virtual:test-{os.getpid()}-{next(_ids)}"


def rig_cfg(*overrides: str):
    """The paper's observer scenario at 50 Hz: timeouts of 60-100 ms ride through the
    scheduling stalls of a loaded 2-core machine (the rate itself is not under test)."""
    return config.load(RIG_CONFIG, ["rig.rate_hz=50", "rig.collect_window=0.9", *overrides])


def run_pair(cfg, *, duration_s: float, plant_kwargs: dict | None = None, log=None,
             during=None, bus: str | None = None, control_bus=lambda bus: bus):
    """Run plant (thread) and controller (this thread) on one virtual bus; return both.

    ``control_bus(bus)`` may wrap the controller's bus (e.g. to make it fail).
    """
    bus = bus or unique_bus()
    with open_bus(bus) as plant_bus, open_bus(bus) as controller_bus:
        plant = PlantNode(cfg, plant_bus, **(plant_kwargs or {}))
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        node = ControllerNode(cfg, control_bus(controller_bus), duration_s=duration_s, log=log)
        if during is not None:
            threading.Thread(target=during, args=(node, plant), daemon=True).start()
        try:
            summary = node.run()
        finally:
            plant.stop()
            thread.join(5.0)
    return summary, node, plant
