"""Plant schemes: cost of one step (µs), the paper simulation (ms, and vs NumPy), a slender second."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from _timing import median_us

from beamrig import config
from beamrig.model.simulation import make_plant, simulate
from beamrig.offline import simulate_configured

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # tests.reference
from tests.reference import plant_reference  # noqa: E402

TARGETS = {
    "plant_step_us_energy_n41": ("<=", 50.0),  # the simulated plant node steps once per cycle
    "plant_step_us_paper_n41": ("<=", 50.0),
    "slender_sim_ms_per_s": ("<=", 20.0),  # issue 12: 1 s of the strip at 1 kHz, 41 nodes
    # issue 13: every non-ideality on, at most twice the ideal step measured in the same run
    "plant_step_full_vs_ideal_ratio": ("<=", 2.0),
}
#: issue 13's "all non-idealities on" (the banded ones; modal damping, a rank-r Woodbury
#: term, is measured separately as plant_step_us_energy_n41_full_modal)
FULL_PLANT = ["plant.rotary_inertia=0.01", "plant.tip_mass=0.01", "plant.damping.kelvin_voigt=0.002",
              "plant.actuator.bandwidth_hz=5", "plant.actuator.delay_s=0.015",
              "plant.actuator.force_resolution=1e-4", "plant.friction.coulomb_N=0.002",
              "plant.friction.viscous_Ns_per_m=0.05"]


def _median_ms(fn, repeats: int = 5) -> float:
    fn()  # JIT and caches warm
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - t0) * 1e3)
    return sorted(samples)[repeats // 2]


def _paper_numpy(cfg) -> np.ndarray:
    """The paper run with the slow NumPy reference step (tests/reference), same law, same steps."""
    plant = make_plant(cfg)  # initial rows and base mass only; stepping below is NumPy
    prev, cur = plant.w_previous.copy(), plant.w.copy()
    c, dt = cfg.control, cfg.time.dt
    for _ in range(cfg.steps - 1):
        u = -c.c0 * cur[-1] - c.c1 * (cur[-1] - prev[-1]) / dt
        u = min(max(u, -c.force_limit), c.force_limit)
        nxt = plant_reference.paper_step(prev, cur, dt=dt, dx=cfg.grid.dx, eps=cfg.model.eps,
                                         mass=cfg.model.base_mass, force=u, clamped=False)
        prev, cur = cur, nxt
    return cur


def run() -> dict[str, float]:
    out = {}
    for n, dx in ((41, 0.025), (161, 0.00625)):
        cfg = config.load("embedded:paper", [f"grid.dx={dx}", f"time.dt={dx * 0.4}"])
        for scheme in ("energy", "paper"):
            plant = make_plant(cfg, scheme=scheme)
            out[f"plant_step_us_{scheme}_n{n}"] = median_us(lambda plant=plant: plant.step(0.01), inner=200)
    for name, sets in (("full", FULL_PLANT), ("full_modal", FULL_PLANT + ["plant.damping.modal_ratio=0.01"])):
        plant = make_plant(config.load("embedded:paper", ["sim.scheme=energy", *sets]))
        out[f"plant_step_us_energy_n41_{name}"] = median_us(lambda plant=plant: plant.step(0.01), inner=200)
    out["plant_step_full_vs_ideal_ratio"] = out["plant_step_us_energy_n41_full"] / out["plant_step_us_energy_n41"]
    cfg = config.load("embedded:paper")
    paper_ms = _median_ms(lambda: simulate(cfg))
    out["simulate_paper_ms"] = paper_ms
    out["paper_sim_ms"] = paper_ms  # the name issue 15 item 6 asks for
    final = _paper_numpy(cfg)
    numpy_ms = _median_ms(lambda: _paper_numpy(cfg), repeats=3)
    out["paper_sim_numpy_ms"] = numpy_ms
    out["paper_sim_numpy_ratio"] = numpy_ms / paper_ms  # > 1: the numba run is that much faster
    out["paper_sim_numpy_max_diff"] = float(np.max(np.abs(final - simulate(cfg).w[-1])))
    strip = config.load("embedded:aluminium-strip", ["observer.enabled=false"])
    second = config.replaced(strip, {"time.duration": strip.time.dt * 1000})  # 1 s at 1 kHz
    out["slender_sim_ms_per_s"] = _median_ms(lambda: simulate(second))
    # informational: the same second on the shipped config's observer (design at start-up included)
    observed = config.replaced(second, {"observer.enabled": True})
    out["slender_sim_observed_ms_per_s"] = _median_ms(lambda: simulate_configured(observed), repeats=3)
    return out
