"""Plant schemes: cost of one step (µs) and of the whole paper simulation (ms)."""

from __future__ import annotations

import time

from _timing import median_us

from beamrig import config
from beamrig.model.simulation import make_plant, simulate

TARGETS = {
    "plant_step_us_energy_n41": ("<=", 50.0),  # the simulated plant node steps once per cycle
    "plant_step_us_paper_n41": ("<=", 50.0),
}


def run() -> dict[str, float]:
    out = {}
    for n, dx in ((41, 0.025), (161, 0.00625)):
        cfg = config.load("embedded:paper", [f"grid.dx={dx}", f"time.dt={dx * 0.4}"])
        for scheme in ("energy", "paper"):
            plant = make_plant(cfg, scheme=scheme)
            out[f"plant_step_us_{scheme}_n{n}"] = median_us(lambda: plant.step(0.01), inner=200)
    cfg = config.load("embedded:paper")
    simulate(cfg)
    samples = []
    for _ in range(5):
        t0 = time.perf_counter()
        simulate(cfg)
        samples.append((time.perf_counter() - t0) * 1e3)
    out["simulate_paper_ms"] = sorted(samples)[2]
    return out
