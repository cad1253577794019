"""Observer: one step (µs, after JIT) at N = 41/161/641, vs its NumPy reference; kernel solves (ms);
the modal observer's step at K = 8 (aluminium strip, 41 nodes, 5 kHz) and its start-up design (ms)."""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

from _timing import median_us

from beamrig.observer.kernel import solve_kernel
from beamrig.observer.modal import ModalObserver
from beamrig.observer.observer import Observer

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root, for tests.reference
from tests.reference.observer_reference import ReferenceObserver  # noqa: E402

TARGETS = {
    "observer_step_us_n41": ("<=", 2.0),  # the live loop calls it once per period
    "observer_speedup_vs_numpy_n41": (">=", 30.0),
    "kernel_solve_ms_n41": ("<=", 5.0),  # uncached
    "kernel_solve_ms_n641": ("<=", 1000.0),
    "modal_observer_step_us_k8": ("<=", 2.0),  # issue 12: the slender beam's live observer
}

#: the 500 × 30 × 2 mm aluminium strip (ε = 4.24e-6) at 5 kHz, Δt = 0.2 ms / 85.7 ms: its
#: 8th mode (ω = 578) lies below the Nyquist frequency only above ≈ 2 kHz (1 kHz gives K ≤ 5)
STRIP_EPS, STRIP_DT = 4.24e-6, 0.0023332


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
        out[f"observer_step_us_n{nodes}"] = median_us(lambda step=step: step(1e-3, 0.0, 0.0), inner=5000)
        if nodes == 41:
            ref_us = median_us(lambda ref=ref: ref.step(1e-3, 0.0, 0.0), inner=200)
            out["observer_step_us_numpy_n41"] = ref_us
            out["observer_speedup_vs_numpy_n41"] = ref_us / out["observer_step_us_n41"]
    out["kernel_solve_ms_n41"] = _solve_ms(41, 21)
    out["kernel_solve_ms_n641"] = _solve_ms(641, 5)
    out["kernel_solve_ms_characteristics_n641"] = _solve_ms_characteristics(641)
    out.update(_modal())
    return out


def _modal() -> dict[str, float]:
    t0 = time.perf_counter()
    obs = ModalObserver(eps=STRIP_EPS, nodes=41, dt=STRIP_DT, modes=8, process_noise=1e-3,
                        noise=(2e-6, 1e-5, 2e-6))
    design_ms = (time.perf_counter() - t0) * 1e3  # eigh, two expm, one DARE (scipy warm)
    step = obs.step
    step(0.0, 0.0, 0.0)  # prime (and JIT / cache load)
    return {"modal_observer_step_us_k8": median_us(lambda: step(1e-3, 0.0, 0.0), inner=5000),
            "modal_observer_design_ms_k8": design_ms}


def _solve_ms_characteristics(nodes: int) -> float:
    dx = 1.0 / (nodes - 1)
    solve_kernel(1.0, dx, "characteristics", cache=False)
    t0 = time.perf_counter()
    solve_kernel(1.0, dx, "characteristics", cache=False)
    return (time.perf_counter() - t0) * 1e3
