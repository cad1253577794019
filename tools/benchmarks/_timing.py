"""Shared timing helper for the benchmark modules (median of repeats)."""

from __future__ import annotations

import statistics
import time


def median_us(fn, *, inner: int = 1000, repeats: int = 15) -> float:
    """Median over ``repeats`` of the mean time of ``inner`` calls of ``fn()``, in µs."""
    fn()
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        for _ in range(inner):
            fn()
        samples.append((time.perf_counter_ns() - t0) / inner / 1e3)
    return statistics.median(samples)


def median_after_sleep_us(fn, *, samples: int = 2000, sleep_s: float = 0.0005) -> float:
    """Median time of one ``fn()`` called after a ``sleep_s`` sleep each time, in µs: what a
    call costs in a loop that sleeps between cycles (cold caches), not back to back."""
    fn()
    times = []
    for _ in range(samples):
        time.sleep(sleep_s)
        t0 = time.perf_counter_ns()
        fn()
        times.append(time.perf_counter_ns() - t0)
    return statistics.median(times) / 1e3
