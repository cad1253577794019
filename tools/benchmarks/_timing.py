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
