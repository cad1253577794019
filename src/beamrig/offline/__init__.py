"""The offline side: runs as configured, their figures, and their logs.

``observer.enabled: false`` runs the collocated law (paper (22)); ``true`` feeds
the controller the backstepping observer's estimate (paper (38)), the observer
driven by the tip measurements w(0), φ(0) and the encoder W
(:mod:`.observed`).  :mod:`.log` writes a run in the live log's format
(``beamrig simulate --log``).
"""

from __future__ import annotations

from pathlib import Path

from ..config import Config
from ..model.simulation import SimulationResult, simulate


__all__ = ["plot_configured", "simulate_configured"]


def simulate_configured(cfg: Config) -> SimulationResult:
    """Run ``cfg`` offline: the collocated law, or the observer-based law when enabled.

    ``control.law: lqr`` always runs on the observer's estimate (it feeds back the whole
    state; ``observer.enabled`` is the passivity law's choice), after the start-up check
    that refuses an LQG loop growing on the plant's model (:func:`beamrig.laws.loop.check_stable`).
    """
    if not cfg.observer.enabled and cfg.control.law == "passivity":
        return simulate(cfg)
    from .observed import simulate_observed
    if cfg.control.law == "lqr":
        from ..laws.loop import check_stable
        check_stable(cfg)
    return simulate_observed(cfg)


def plot_configured(result: SimulationResult, outdir: str | Path) -> list[Path]:
    """The figures of one run (plus the paper's observer figures for an observed run)."""
    from ..plots import plot_observer, plot_simulation
    written = plot_simulation(result, outdir)
    if "observer_w_hat" in result.extra:
        from .observed import companion_runs
        written += plot_observer(result, companion_runs(result), outdir)
    return written
