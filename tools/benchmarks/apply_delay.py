"""When the drive applies the command: the sample-to-application delay, ``drive.apply`` on_arrival vs on_sync.

The native drive applies a FORCE_COMMAND when it arrives (``on_arrival``): the delay from the
sample (the tip sensor and the encoder sample at SYNC) to the force is the loop's latency and
varies with it; with ``on_sync`` the latest command acts at the next SYNC, a fixed period.  The
simulated drive measures the delay of every applied command on its host clock (the plant's
``apply_delay_*_us``).  Both modes run at 1 kHz on a virtual bus against the plant thread,
in lockstep (the controller waits for each cycle's replies, the drive's watchdog counts
cycles: a host stall delays a command, as it would on the bench, but faults no run),
alternated (A B A B A B: ``REPEATS`` each, ``BEAMRIG_BENCH_SECONDS`` each, at most 10 s) so
that the machine's load falls on both alike; the metrics are medians over the repeats:
``apply_delay_<mode>_{p50,p99,max}_us`` and ``apply_delay_on_sync_vs_on_arrival_p99_spread``
(on_sync's p99 − p50 over on_arrival's: how much steadier the fixed delay is).
"""

from __future__ import annotations

import os
import random
import statistics
import sys
import threading

from beamrig import config
from beamrig.protocol.bus import open_bus
from beamrig.rig.controller import ControllerNode
from beamrig.rig.plant_node import PlantNode

SECONDS = min(10.0, float(os.environ.get("BEAMRIG_BENCH_SECONDS", "60")))
REPEATS = 3
CONFIG = "embedded:paper-observer"
MODES = ("on_arrival", "on_sync")

TARGETS = {
    # a fixed one-period delay: p50 within 10 % of the 1 ms period, p99 within 20 %
    "apply_delay_on_sync_p50_us": ("<=", 1100.0),
    "apply_delay_on_sync_p99_us": ("<=", 1200.0),
}


def _run(apply: str) -> dict:
    cfg = config.load(CONFIG, ["rig.rate_hz=1000", "rig.lockstep=true", f"drive.apply={apply}"])
    bus = f"virtual:apply-{os.getpid()}-{apply}-{random.random()}"
    with open_bus(bus) as plant_bus, open_bus(bus) as control_bus:
        plant = PlantNode(cfg, plant_bus)  # lockstep, the watchdog on cycles
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        try:
            summary = ControllerNode(cfg, control_bus, duration_s=SECONDS).run()
        finally:
            plant.stop()
            thread.join(5)
    out = plant.summary()
    if summary.fault is not None:
        print(f"bench: apply_delay {apply} run faulted: {summary.fault}: {summary.fault_message}", file=sys.stderr)
    out["latency_p99_us"] = summary.timing.latency_p99_us
    return out


def run() -> dict[str, float]:
    runs: dict[str, list[dict]] = {mode: [] for mode in MODES}
    for _ in range(REPEATS):
        for mode in MODES:
            runs[mode].append(_run(mode))
    out: dict[str, float] = {}
    for mode in MODES:
        for stat in ("p50", "p99", "max"):
            out[f"apply_delay_{mode}_{stat}_us"] = statistics.median(r[f"apply_delay_{stat}_us"] for r in runs[mode])
        out[f"apply_delay_{mode}_loop_latency_p99_us"] = statistics.median(r["latency_p99_us"] for r in runs[mode])
    spread = {m: out[f"apply_delay_{m}_p99_us"] - out[f"apply_delay_{m}_p50_us"] for m in MODES}
    out["apply_delay_on_sync_vs_on_arrival_p99_spread"] = spread["on_sync"] / spread["on_arrival"]
    return out
