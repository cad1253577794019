"""Observer: one step (µs, after JIT) at N = 41/161/641, vs its NumPy reference; kernel solves (ms)."""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

from _timing import median_us

from beamrig.observer.kernel import solve_kernel
from beamrig.observer.observer import Observer

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root, for tests.reference
from tests.reference.observer_reference import ReferenceObserver  # noqa: E402

TARGETS = {
    "observer_step_us_n41": ("<=", 2.0),  # the live loop calls it once per period
    "observer_speedup_vs_numpy_n41": (">=", 30.0),
    "kernel_solve_ms_n41": ("<=", 5.0),  # uncached
    "kernel_solve_ms_n641": ("<=", 1000.0),
}


def _observer_pair(nodes: int) -> tuple[Observer, ReferenceObserver]:
    dx = 1.0 / (nodes - 1)
    kernel = solve_kernel(1.0, dx, cache=False)
    args = dict(eps=1.0, dt=0.4 * dx, c0_tilde=0.75)
    obs = Observer(kernel, dx=dx, variant="complete", **args)
    ref = ReferenceObserver(kernel, variant="complete", initial_shape=kernel.x * 0.0, **args)
    for o in (obs, ref):
        o.step(0.0, 0.0, 0.0)
    return obs, ref


def _solve_ms(nodes: int, repeats: int) -> float:
    dx = 1.0 / (nodes - 1)
    solve_kernel(1.0, dx, cache=False)  # JIT / numba cache load
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        solve_kernel(1.0, dx, cache=False)
        samples.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(samples)


def run() -> dict[str, float]:
    out = {}
    for nodes in (41, 161, 641):
        obs, ref = _observer_pair(nodes)
        step = obs.step
        out[f"observer_step_us_n{nodes}"] = median_us(lambda: step(1e-3, 0.0, 0.0), inner=5000)
        if nodes == 41:
            ref_us = median_us(lambda: ref.step(1e-3, 0.0, 0.0), inner=200)
            out["observer_step_us_numpy_n41"] = ref_us
            out["observer_speedup_vs_numpy_n41"] = ref_us / out["observer_step_us_n41"]
    out["kernel_solve_ms_n41"] = _solve_ms(41, 21)
    out["kernel_solve_ms_n641"] = _solve_ms(641, 5)
    out["kernel_solve_ms_characteristics_n641"] = _solve_ms_characteristics(641)
    return out


def _solve_ms_characteristics(nodes: int) -> float:
    dx = 1.0 / (nodes - 1)
    solve_kernel(1.0, dx, "characteristics", cache=False)
    t0 = time.perf_counter()
    solve_kernel(1.0, dx, "characteristics", cache=False)
    return (time.perf_counter() - t0) * 1e3
