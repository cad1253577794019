"""Run the controller against the simulated plant in this process, with either drive."""

from __future__ import annotations

import threading

from beamrig.protocol.bus import open_bus
from beamrig.rig.controller import ControllerNode
from beamrig.rig.plant_node import PlantNode
from tests.rig.live import unique_bus


def run_loop(cfg, *, duration_s: float, armed_from: int = 0, before=None, clear_fault: bool = False,
             log=None, plant_delay_s: float = 0.0):
    """Lockstep plant thread + controller on one virtual bus; the commands per cycle too.

    ``armed_from``: the drive backend reports "armed" from this SYNC cycle on, so the
    enable (and the controlled part of the run) starts at a chosen cycle.  ``before(node,
    plant)`` runs just before the loop (to wrap what a test watches).  ``plant_delay_s``:
    the plant (and its drive's boot-up) starts this long after the controller.
    """
    bus = unique_bus()
    with open_bus(bus, filters=None) as plant_bus, open_bus(bus, filters=None) as controller_bus:
        plant = PlantNode(cfg, plant_bus, mode="lockstep")
        thread = threading.Thread(target=plant.run, daemon=True)
        # the delay counts from the loop's start: building the controller (numba caches) can
        # itself take seconds on a loaded host, which would hide the delay from the start-up
        starter = threading.Timer(plant_delay_s, thread.start)
        node = ControllerNode(cfg, controller_bus, duration_s=duration_s, clear_fault=clear_fault, log=log)
        commands: dict[int, float] = {}
        send = node.drive.command

        def record(force_n: float, cycle: int) -> None:
            if node.status.phase.name == "RUNNING":
                commands[cycle] = force_n
            send(force_n, cycle)

        node.drive.command = record
        dispatch = node.drive.dispatch

        def held(can_id, data, timestamp):
            got = dispatch(can_id, data, timestamp)
            if node._cycle < armed_from:
                node.drive.armed = False
            return got

        node.drive.dispatch = held
        if before is not None:
            before(node, plant)
        starter.start()
        try:
            summary = node.run().to_json()
        finally:
            plant.stop()
            starter.join()
            thread.join(5.0)
    return summary, node, plant, commands
