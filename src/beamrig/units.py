"""SI ⇄ model units: the only place that converts.

The numerics run in the paper's nondimensional units (length L, time
T = L²√(ρA/EI), force κGA).  The CAN protocol carries SI.  Without a
``model.physical`` block the scale is the identity (1 m, 1 s, 1 N per unit), so a
purely numerical config still runs on the rig.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .config import Config


@dataclass(frozen=True)
class Scaling:
    length_m: float = 1.0  #: one model length unit in metres
    time_s: float = 1.0  #: one model time unit in seconds
    force_n: float = 1.0  #: one model force unit in newtons

    @classmethod
    def from_config(cls, cfg: Config) -> "Scaling":
        p = cfg.model.physical
        if p is None:
            return cls()
        return cls(length_m=p.length, time_s=p.length**2 * math.sqrt(p.rho_A / p.EI),
                   force_n=p.kappa_G_A)

    # Displacements (w, W) are lengths; angles (φ) are already dimensionless.
    def length_to_si(self, value: float) -> float:
        return value * self.length_m

    def length_from_si(self, metres: float) -> float:
        return metres / self.length_m

    def velocity_to_si(self, value: float) -> float:
        return value * self.length_m / self.time_s

    def velocity_from_si(self, metres_per_s: float) -> float:
        return metres_per_s * self.time_s / self.length_m

    def force_to_si(self, value: float) -> float:
        return value * self.force_n

    def force_from_si(self, newtons: float) -> float:
        return newtons / self.force_n

    def time_to_si(self, value: float) -> float:
        return value * self.time_s

    def time_from_si(self, seconds: float) -> float:
        return seconds / self.time_s

    def frequency_to_hz(self, omega: float) -> float:
        """Angular frequency in model units → Hz."""
        return omega / (2.0 * math.pi * self.time_s)
