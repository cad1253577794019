"""The heatmap of a two-key study (the metric over the grid; failed points blank)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..plots import pyplot, save


def heatmaps(outdir: str | Path, axes, rows: list[dict[str, Any]], metrics: list[str]) -> list[Path]:
    """One PNG per metric over the two axes that vary (none unless exactly two do)."""
    varied = [a for a in axes if len(a.values) > 1]
    if len(varied) != 2:
        return []
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    ya, xa = varied
    plt = pyplot()
    written: list[Path] = []
    for metric in metrics:
        grid = np.full((len(ya.values), len(xa.values)), np.nan)
        for row in rows:
            value = row.get(metric)
            if isinstance(value, (int, float)) and math.isfinite(value):
                grid[ya.values.index(row["values"][ya.key]), xa.values.index(row["values"][xa.key])] = value
        fig, ax = plt.subplots(figsize=(6, 4.5))
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis",
                          extent=_extent(xa.values) + _extent(ya.values))
        fig.colorbar(image, ax=ax, label=metric)
        ax.set_xlabel(xa.key)
        ax.set_ylabel(ya.key)
        ax.set_title(f"{metric} (blank: failed or not finite)")
        save(fig, outdir, f"sweep-{metric}.png", written)
        plt.close(fig)
    return written


def _extent(values) -> list[float]:
    """Cell edges for numeric values (half a step beyond the ends), else the index."""
    if all(isinstance(v, (int, float)) for v in values) and len(values) > 1:
        lo, hi = float(values[0]), float(values[-1])
        half = (hi - lo) / (len(values) - 1) / 2
        return [lo - half, hi + half]
    return [-0.5, len(values) - 0.5]
