"""Slow, obviously-correct reference of the drive (model/actuator.py): plain Python, one piece at a time."""

from __future__ import annotations

import math

import numpy as np


class Actuator:
    """Quantise → delay → lag, in model units; ``mean_force(command)`` once per step (reference).

    Parameters
    ----------
    dt : float
        The plant step (model time).
    tau : float or None
        Lag time constant (model time); None: no lag.
    delay : float
        Transport delay (model time), ≥ 0.
    resolution : float
        Force quantisation step (model force); 0: none.
    """

    def __init__(self, dt: float, tau: float | None, delay: float, resolution: float) -> None:
        self.dt = dt
        self.tau = tau
        self.resolution = resolution
        steps = delay / dt
        self._k = int(math.floor(steps + 1e-12))
        self._f = max(steps - self._k, 0.0) if steps - self._k > 1e-12 else 0.0
        self._history = np.zeros(self._k + 2)  # U_{n-k-1} … U_n (ring buffer)
        self._head = 0
        self.force = 0.0  #: F at the start of the next step

    @property
    def ideal(self) -> bool:
        return self.tau is None and self._k == 0 and self._f == 0.0 and self.resolution == 0.0

    def _piece(self, u: float, span: float) -> float:
        """Advance F over ``span`` under a constant input ``u``; returns ∫F over it."""
        if self.tau is None:
            self.force = u
            return u * span
        decay = math.exp(-span / self.tau)
        integral = u * span + (self.force - u) * self.tau * (1.0 - decay)
        self.force = u + (self.force - u) * decay
        return integral

    def mean_force(self, command: float) -> float:
        """The mean force F̄ over this step for the command ``command`` (held over it)."""
        q = self.resolution
        if q > 0.0:
            command = round(command / q) * q
        size = self._history.size
        self._head = (self._head + 1) % size
        self._history[self._head] = command
        now = self._history[(self._head - self._k) % size]
        if self._f == 0.0:
            return self._piece(now, self.dt) / self.dt
        before = self._history[(self._head - self._k - 1) % size]
        first = self._piece(before, self._f * self.dt)
        return (first + self._piece(now, (1.0 - self._f) * self.dt)) / self.dt
