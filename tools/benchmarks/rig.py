"""The live loop against the simulated plant: timing at 1 kHz and the highest clean rate.

Runs the controller in this process against (1) a plant thread on a virtual bus
and (2) a plant process on udp_multicast, each for ``BEAMRIG_BENCH_SECONDS``
(default 60) at 1 kHz, (3) the same with the bench rig's real-time settings
(SCHED_FIFO 80 and a CPU of its own; applied only where permitted — no busy poll:
a FIFO thread that polls trips the kernel's RT throttling); then sweeps the rate on the virtual bus (5 s each) for the
highest one with < 0.1 % missed cycles and no fault.  Beside them: the CAN wire
time of one cycle at 1 Mbit/s (the bench rig's own limit, which no software
speed-up can beat).
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
import threading

from beamrig import config
from beamrig.protocol import frames as F
from beamrig.protocol.bus import open_bus
from beamrig.rig.controller import ControllerNode
from beamrig.rig.plant_node import PlantNode

SECONDS = float(os.environ.get("BEAMRIG_BENCH_SECONDS", "60"))
CONFIG = "embedded:paper-observer"
SWEEP_HZ = (250, 500, 1000, 1500, 2000, 2500, 3000, 4000, 5000)

TARGETS = {
    "loop_compute_p99_us": ("<=", 20.0),
    "sensor_to_command_p99_us": ("<=", 200.0),
    "missed_cycle_fraction_1khz": ("<", 0.001),
    "max_rate_hz": (">=", 2000.0),
}


def _virtual_run(rate_hz: float, seconds: float) -> dict:
    cfg = config.load(CONFIG, [f"rig.rate_hz={rate_hz}"])
    bus = f"virtual:bench-{os.getpid()}-{rate_hz}-{random.random()}"
    with open_bus(bus) as plant_bus, open_bus(bus) as control_bus:
        plant = PlantNode(cfg, plant_bus, watchdog="wall")  # realtime semantics: a stall is a fault
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        try:
            return ControllerNode(cfg, control_bus, duration_s=seconds).run()
        finally:
            plant.stop()
            thread.join(5)


#: the optional real-time settings of the bench rig (reported in the summary's ``realtime``)
RT_SETS = ["rig.realtime_priority=80", "rig.cpu=1"]


def _udp_run(seconds: float, extra: list[str] = ()) -> dict:
    bus = f"udp_multicast:{random.randrange(20000, 60000)}"
    plant = subprocess.Popen([sys.executable, "-m", "beamrig", "plant", "--bus", bus, "--config",
                              CONFIG, "--watchdog", "wall"], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    try:
        for line in plant.stderr:
            if line.startswith("plant: ready"):
                break
        cfg = config.load(CONFIG, ["rig.rate_hz=1000", *extra])
        with open_bus(bus) as control_bus:
            return ControllerNode(cfg, control_bus, duration_s=seconds).run()
    finally:
        plant.terminate()
        plant.wait(10)


def run() -> dict[str, float]:
    out: dict[str, float] = {}
    virtual = _virtual_run(1000, SECONDS)
    udp = _udp_run(SECONDS)
    udp_rt = _udp_run(SECONDS, RT_SETS)  # SCHED_FIFO + own CPU, where permitted
    out["udp_rt_settings_applied"] = float(sum("set" in line.split(":")[-1] for line in udp_rt["realtime"]))
    for name, s in (("virtual", virtual), ("udp", udp), ("udp_rt", udp_rt)):
        for key in ("lateness_p50_us", "lateness_p99_us", "lateness_p999_us", "lateness_max_us",
                    "latency_p50_us", "latency_p99_us", "compute_p50_us", "compute_p99_us"):
            out[f"{key}_1khz_{name}"] = s[key]
        out[f"missed_cycle_fraction_1khz_{name}"] = s["missed_cycle_fraction"]
        out[f"faulted_1khz_{name}"] = float(s["fault"] is not None)
    out["loop_compute_p99_us"] = virtual["compute_p99_us"]
    out["sensor_to_command_p99_us"] = virtual["latency_p99_us"]
    out["missed_cycle_fraction_1khz"] = virtual["missed_cycle_fraction"]
    best = 0.0
    for rate in SWEEP_HZ:
        s = _virtual_run(rate, min(5.0, SECONDS))
        out[f"missed_cycle_fraction_{rate}hz_virtual"] = s["missed_cycle_fraction"]
        if s["fault"] is None and s["missed_cycle_fraction"] < 0.001:
            best = float(rate)
        else:
            break
    out["max_rate_hz"] = best
    wire = F.cycle_wire_time_s(1e-3)
    out["can_cycle_wire_time_us_1mbit"] = wire * 1e6
    out["can_max_rate_hz_1mbit"] = 1.0 / F.cycle_wire_time_s(1e-3, worst_case=True)
    return out
