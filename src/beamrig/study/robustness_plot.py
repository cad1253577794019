"""The robustness map: settling time and stability over the varied keys (one key: a curve; two: a map)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..plots import pyplot, save


def robustness_map(outdir: str | Path, axes, rows: list[dict[str, Any]], nominal: dict[str, Any]) -> list[Path]:
    """``robustness-<key>.png`` per varied key when one varies, ``robustness-map.png`` when two do."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    varied = [a for a in axes if len(a.values) > 1]
    plt = pyplot()
    written: list[Path] = []
    if len(varied) == 1:
        axis = varied[0]
        x = np.array([r["values"][axis.key] for r in rows], dtype=float)
        settle = np.array([_num(r.get("settling_time_s")) for r in rows])
        stable = np.array([r.get("stable") is True for r in rows])
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(x, settle, "-", color="0.6")
        ax.plot(x[stable], settle[stable], "o", color="tab:blue", label="stable")
        ax.plot(x[~stable], np.where(np.isfinite(settle[~stable]), settle[~stable], 0.0), "x",
                color="tab:red", label="unstable (at 0: no settling)")
        pending = stable & ~np.isfinite(settle)
        if pending.any():
            ax.plot(x[pending], np.zeros(pending.sum()), "o", mfc="none", color="tab:blue",
                    label="stable, not settled within the run")
        if nominal.get("settling_time_s"):
            ax.axhline(2.0 * nominal["settling_time_s"], ls="--", color="0.4", label="2 x nominal settling")
        positive = x[x > 0]
        if positive.size > 2 and positive.max() >= 100 * positive.min():
            ax.set_xscale("symlog", linthresh=positive.min())  # log-spaced grids (0 allowed)
        ax.set_xlabel(axis.key)
        ax.set_ylabel("settling time [s]")
        ax.legend(fontsize=8)
        abscissa = np.array([_num(r.get("spectral_abscissa")) for r in rows])
        if np.any(np.isfinite(abscissa)):
            twin = ax.twinx()
            twin.plot(x, abscissa, ":", color="tab:green")
            twin.axhline(0.0, color="tab:green", lw=0.5)
            twin.set_ylabel("spectral abscissa (dotted)", color="tab:green")
        ax.set_title(f"robustness: {axis.key}")
        save(fig, outdir, f"robustness-{axis.key.replace('.', '_')}.png", written)
        plt.close(fig)
    elif len(varied) == 2:
        ya, xa = varied
        grid = np.full((len(ya.values), len(xa.values)), np.nan)
        for r in rows:
            i, j = ya.values.index(r["values"][ya.key]), xa.values.index(r["values"][xa.key])
            s = _num(r.get("settling_time_s"))
            grid[i, j] = s if r.get("stable") is True else np.nan
        fig, ax = plt.subplots(figsize=(6, 4.5))
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis",
                          extent=_extent(xa.values) + _extent(ya.values))
        fig.colorbar(image, ax=ax, label="settling time [s] (blank: unstable or failed)")
        ax.set_xlabel(xa.key)
        ax.set_ylabel(ya.key)
        ax.set_title("robustness map")
        save(fig, outdir, "robustness-map.png", written)
        plt.close(fig)
    return written


def _num(value) -> float:
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    return float(value) if number and math.isfinite(value) else np.nan


def _extent(values) -> list[float]:
    lo, hi = float(values[0]), float(values[-1])
    half = (hi - lo) / (len(values) - 1) / 2
    return [lo - half, hi + half]
