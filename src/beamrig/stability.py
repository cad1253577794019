"""The explicit schemes' time-step bound (CFL): Δt ≤ Δx·√ε, in model units.

The paper's finite-difference scheme ((39)–(41)) and the backstepping observer's step
are explicit: stable only when the wave of speed 1/√ε crosses at most one cell per step.
This is the one place that states the bound; ``config.py`` refuses a ``sim.scheme: paper``
config beyond it, the backstepping observer a step beyond it, and ``observer.kind: auto``
picks the modal observer there.  Imports nothing of beamrig.
"""

from __future__ import annotations

import math

__all__ = ["cfl_bound", "within_cfl"]

_TOLERANCE = 1e-12  #: relative: a Δt computed as exactly the bound (1/rate in model units) passes


def cfl_bound(dx: float, eps: float) -> float:
    """The largest stable explicit step Δx·√ε."""
    return dx * math.sqrt(eps)


def within_cfl(dt: float, dx: float, eps: float) -> bool:
    """0 < Δt ≤ Δx·√ε (within the rounding of a computed Δt)."""
    return 0.0 < dt <= cfl_bound(dx, eps) * (1.0 + _TOLERANCE)
