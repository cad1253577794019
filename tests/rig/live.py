"""Helpers to run the controller against the simulated plant inside a test."""

from __future__ import annotations

import itertools
import os
import threading
import time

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
    """The paper's observer scenario at 50 Hz (the rate itself is not under test), the
    controller in lockstep with the lockstep plant: it waits for each cycle's replies and
    the plant's drive counts SYNC cycles, so host stalls up to 2 s
    (:data:`beamrig.rig.sync_clock.LOCKSTEP_STALL_S`) lose no frame and trip no watchdog."""
    return config.load(RIG_CONFIG, ["rig.rate_hz=50", "rig.collect_window=0.9", "rig.lockstep=true",
                                    *overrides])


def realtime_cfg(*overrides: str):
    """As :func:`rig_cfg` with realtime semantics: the collect window, wall-clock timeouts."""
    return rig_cfg("rig.lockstep=false", *overrides)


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
            summary = node.run().to_json()
        finally:
            plant.stop()
            thread.join(5.0)
    return summary, node, plant


class StallMeter:
    """The longest this process was held up, measured by a thread that sleeps 1 ms at a
    time (its oversleep: descheduling by a loaded host, or the GIL held elsewhere).

    A test that is *meant* to fail when the host stalls (a wall-clock watchdog, a timing
    bound) runs it and skips, naming the measured stall, instead of failing.
    """

    def __init__(self) -> None:
        self.max_gap_s = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(0.001):
            now = time.monotonic()
            self.max_gap_s = max(self.max_gap_s, now - last - 0.001)
            last = now

    def __enter__(self) -> "StallMeter":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(1.0)

    def skip_if_stalled(self, limit_s: float, what: str) -> None:
        """Skip the test if a stall longer than ``limit_s`` was measured."""
        import pytest

        if self.max_gap_s > limit_s:
            pytest.skip(f"host stalled {self.max_gap_s * 1e3:.0f} ms (> {limit_s * 1e3:.0f} ms): {what}")
