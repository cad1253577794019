"""The control laws' fused step (observer step + law, one numba call, µs after JIT), side by side
in one run: ``control.law: lqr`` against ``passivity`` on the same observer, the modal observer
at K = 8 (the aluminium strip at 5 kHz, as ``modal_observer_step_us_k8``) and the backstepping
observer at N = 41 with the LQR on K = 8 projected modes; plus the LQR's start-up design (ms).

The kernels are called directly with the arrays ``ControlStep`` passes them (its start-up
stability check is not timed here: the strip's undamped element model lets the modes above K
grow under K = 8, which the check refuses; the cost per cycle does not depend on it)."""

from __future__ import annotations

import math
import time

from _timing import median_us

from beamrig import config
from beamrig.laws import law_arrays, make_law
from beamrig.observer import make_observer
from beamrig.observers import load, observer_row
from beamrig.rig.control_step import LENGTH_M, LQR_FUSED_STEPS, NEWTONS, TIME_S, WIRE_LIMIT_N

TARGETS = {
    "lqr_step_us_k8": ("<=", 2.0),  # issue 26: the LQR's fused live step at K = 8
}

#: the strip at 5 kHz: its 8th mode lies below the modal observer's Nyquist fraction there
STRIP_DT = 0.0023332


def _io():
    import numpy as np

    io = np.zeros(9)
    io[LENGTH_M] = io[TIME_S] = io[NEWTONS] = 1.0
    io[WIRE_LIMIT_N] = 1e9
    return io


def _fused(cfg, law_name: str):
    """(call, design_ms): one fused step of ``cfg`` under ``law_name``, as ControlStep calls it."""
    cfg = config.replaced(cfg, {"control.law": law_name})
    observer = make_observer(cfg)
    t0 = time.perf_counter()
    law = make_law(cfg, observer, cfg.rig.slew_limit, cfg.time.dt)
    design_ms = (time.perf_counter() - t0) * 1e3
    step = LQR_FUSED_STEPS[observer.kind] if law_name == "lqr" else load(observer_row(observer.kind).fused_step)
    args = (*observer.arrays, *law_arrays(law), _io())
    step(*args, 0.0, 0.0, 0.0, math.nan, True)  # prime (and JIT / cache load)
    return (lambda: step(*args, 1e-3, 0.0, 0.0, math.nan, True)), design_ms


def run() -> dict[str, float]:
    out: dict[str, float] = {}
    strip = config.load("embedded:aluminium-strip", [f"time.dt={STRIP_DT}", "observer.modes=8",
                                                     "control.lqr.modes=8", "observer.kind=modal"])
    paper = config.load("embedded:paper-observer", ["control.lqr.modes=8"])
    for label, cfg in (("k8", strip), ("backstepping_k8", paper)):
        lqr, design_ms = _fused(cfg, "lqr")
        passivity, _ = _fused(cfg, "passivity")
        out[f"lqr_step_us_{label}"] = median_us(lqr, inner=5000)
        out[f"passivity_step_us_{label}"] = median_us(passivity, inner=5000)
        out[f"lqr_vs_passivity_step_ratio_{label}"] = out[f"lqr_step_us_{label}"] / out[f"passivity_step_us_{label}"]
        out[f"lqr_design_ms_{label}"] = design_ms
    return out
