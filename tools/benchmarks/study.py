"""Studies: sweep throughput on every local core and on one (same run), identify on a 60 s log.

``sweep_runs_per_s``: a 24-point grid of the aluminium strip (8.6 s at 1 kHz each, ≈ 0.9 s
of compute per point here) through :func:`beamrig.study.run_grid`, wall time from the call
to the last row, worker start-up (spawn, imports, numba cache loads) included — what a user
waits for.  ``sweep_parallel_ratio`` is the all-workers rate over the one-worker rate;
``load_average_1min`` says how busy the host was (the machine is shared: other processes
take cores from both runs), and ``host_parallel_ratio_before``/``_after`` how much a second
process gained the host's own pure-Python loops just before and after (2.0 on two idle
cores): the sweep cannot beat it.  ``sweep_cpu_s_per_run`` (worker CPU time per point, start-up
included) shows whether the pool itself costs anything.  ``identify_s``: :func:`beamrig.identify.identify` on a 60 s,
1 kHz simulated tap test of ``bench.yaml`` (read, ERA, fit), median of 3.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

from beamrig import config
from beamrig.identify import identify
from beamrig.study import grid_points, parse_vary, run_grid
from beamrig.study.points import SimulatePoint
from beamrig.study.runner import default_workers

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # tests.identify
from tests.identify.simulated import tap_test  # noqa: E402

TARGETS = {
    "sweep_parallel_ratio": (">=", 1.8),  # issue 17, on 2 cores
}
STRIP = ["time.duration=100"]
VARY = ["initial.shape_amplitude=0.05:0.15:4", "control.physical.damping_Ns_per_m=30:55:6"]


def _rate(task, points, workers: int) -> tuple[float, float]:
    """(points per wall second, worker CPU seconds per point) of one grid."""
    before = os.times()
    t0 = time.perf_counter()
    rows = run_grid(task, points, workers=workers)
    elapsed = time.perf_counter() - t0
    after = os.times()
    failed = [r for r in rows if "error" in r]
    if failed:
        raise RuntimeError(f"sweep benchmark point failed: {failed[0]}")
    cpu = (after.children_user + after.children_system) - (before.children_user + before.children_system)
    return len(points) / elapsed, cpu / len(points)


def _spin(n: int) -> None:
    x = 0
    for i in range(n):
        x += i * i


def host_parallel_ratio(workers: int, n: int = 3_000_000) -> float:
    """What the host allows right now: pure-Python loops per second on ``workers``
    processes over one process (2.0 on two idle cores; other load takes its share)."""
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    rates = []
    for count in (1, workers):
        procs = [ctx.Process(target=_spin, args=(n,)) for _ in range(count)]
        t0 = time.perf_counter()
        for p in procs:
            p.start()
        for p in procs:
            p.join()
        rates.append(count / (time.perf_counter() - t0))
    return rates[1] / rates[0]


def run() -> dict[str, float]:
    task = SimulatePoint(config.load("embedded:aluminium-strip", STRIP))
    points = grid_points([parse_vary(v) for v in VARY])
    task(points[0])  # the numba cache on disk before any worker starts
    workers = default_workers()
    out = {"sweep_workers": float(workers), "load_average_1min": os.getloadavg()[0]}
    out["host_parallel_ratio_before"] = host_parallel_ratio(workers)
    out["sweep_runs_per_s_1worker"], out["sweep_cpu_s_per_run_1worker"] = _rate(task, points, 1)
    out["sweep_runs_per_s"], out["sweep_cpu_s_per_run"] = _rate(task, points, workers)
    out["sweep_parallel_ratio"] = out["sweep_runs_per_s"] / out["sweep_runs_per_s_1worker"]
    out["load_average_1min_after"] = os.getloadavg()[0]
    out["host_parallel_ratio_after"] = host_parallel_ratio(workers)
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "tap.mcap"
        tap_test(log, config.load("embedded:bench"), zetas=[0.01, 0.006, 0.004, 0.003], seconds=60.0)
        samples = []
        for _ in range(3):
            t0 = time.perf_counter()
            identify(log)
            samples.append(time.perf_counter() - t0)
        out["identify_s"] = sorted(samples)[1]
    return out
