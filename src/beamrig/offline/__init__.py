"""Offline runs as configured: the plant, the law, and (when enabled) the observer.

``observer.enabled: false`` runs the collocated law (paper (22)); ``true`` feeds
the controller the backstepping observer's estimate (paper (38)), the observer
driven by the tip measurements w(0), φ(0) and the encoder W.
"""

from __future__ import annotations

from pathlib import Path

from .config import Config
from .model.simulation import SimulationResult, simulate


def simulate_configured(cfg: Config) -> SimulationResult:
    if not cfg.observer.enabled:
        return simulate(cfg)
    from .observed import simulate_observed
    return simulate_observed(cfg)


def plot_configured(result: SimulationResult, outdir: str | Path) -> list[Path]:
    from .plots import plot_simulation
    written = plot_simulation(result, outdir)
    if "observer_w_hat" in result.extra:
        from .observed import plot_observer
        written += plot_observer(result, outdir)
    return written
