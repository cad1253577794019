"""Per-cycle timing record of the live loop: preallocated, summarised after the run."""

from __future__ import annotations

import numpy as np

from .summary import TimingSummary

__all__ = ["CycleStats", "PERCENTILES"]

PERCENTILES = (50.0, 99.0, 99.9)


class CycleStats:
    """Ring of the last ``capacity`` cycles: lateness, latency, compute (µs).

    Writing a cycle is three float stores and an index increment: safe on the
    loop thread (no allocation).
    """

    def __init__(self, capacity: int) -> None:
        self.capacity = max(1, int(capacity))
        self.lateness_us = np.zeros(self.capacity)
        self.latency_us = np.full(self.capacity, np.nan)
        self.compute_us = np.zeros(self.capacity)
        self.count = 0
        self.overruns = 0

    def record(self, lateness_us: float, latency_us: float, compute_us: float, overrun: bool) -> None:
        i = self.count % self.capacity
        self.lateness_us[i] = lateness_us
        self.latency_us[i] = latency_us
        self.compute_us[i] = compute_us
        self.count += 1
        self.overruns += overrun

    def _valid(self, arr: np.ndarray) -> np.ndarray:
        data = arr[: min(self.count, self.capacity)]
        finite: np.ndarray = data[np.isfinite(data)]
        return finite

    def recent_percentile(self, name: str, q: float, window: int = 2000) -> float:
        """Percentile over the last ``window`` cycles: cheap enough for a status line
        (a whole 10-minute ring would hold the GIL for milliseconds)."""
        n = min(self.count, self.capacity, window)
        if n == 0:
            return float("nan")
        end = self.count % self.capacity
        idx = np.arange(end - n, end) % self.capacity
        data = getattr(self, name)[idx]
        data = data[np.isfinite(data)]
        return float(np.percentile(data, q)) if data.size else float("nan")

    def summary(self) -> TimingSummary:
        """``lateness_p50_us``, …, ``latency_p99_us``, ``compute_p99_us``, ``…_max_us`` over the ring."""
        out: dict[str, float] = {}
        for name in ("lateness", "latency", "compute"):
            data = self._valid(getattr(self, f"{name}_us"))
            for q in PERCENTILES:
                key = f"{name}_p{q:g}_us".replace(".", "")
                out[key] = float(np.percentile(data, q)) if data.size else float("nan")
            out[f"{name}_max_us"] = float(data.max()) if data.size else float("nan")
        return TimingSummary(**out)
