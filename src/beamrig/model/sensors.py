"""The plant's sensors: w(0), φ(0) (tip sensor) and W (encoder) as a real bench reads them.

``plant.sensor`` (SI) is the truth of the simulated sensors, applied in this order:
delay (linear interpolation between the plant's steps), bias, white Gaussian noise,
quantisation (round to the nearest step).  The offline runs and the simulated plant
node use this one chain.  ``observer.noise``/``observer.quantisation`` (model units)
are older, offline-only keys: they still add their noise and quantisation after this
chain, and they are what the modal observer's Kalman gain is designed for — the
controller's belief — where ``plant.sensor`` is what the plant does.
"""

from __future__ import annotations

import math

import numpy as np

from ..config import Config

__all__ = ["SensorChain", "sensor_chain"]


class SensorChain:
    """``read(w0, phi0, W)`` → the measured values (model units); call once per plant step."""

    def __init__(self, cfg: Config, step: float | None = None) -> None:
        s = cfg.plant.sensor
        scale = cfg.scaling
        length = scale.length_per_metre()
        factors = np.array([length, 1.0, length])
        self.sigma = factors * [s.noise.w0, s.noise.phi0, s.noise.W]
        self.bias = factors * [s.bias.w0, s.bias.phi0, s.bias.W]
        self.step = factors * [s.quantisation.w0, s.quantisation.phi0, s.quantisation.W]
        self.rng = np.random.default_rng(s.seed)
        dt = cfg.time.dt if step is None else step
        lag = scale.time_from_si(s.delay_s) / dt
        self._k = int(math.floor(lag + 1e-12))
        self._f = lag - self._k if lag - self._k > 1e-12 else 0.0
        self._history = np.zeros((self._k + 2, 3))
        self._count = 0

    def read(self, w0: float, phi0: float, base: float) -> np.ndarray:
        size = self._history.shape[0]
        self._history[self._count % size] = (w0, phi0, base)
        self._count += 1
        newest = self._count - 1
        # before the first sample the sensor saw the initial state (the beam was held there)
        a = self._history[max(newest - self._k, 0) % size]
        if self._f:
            b = self._history[max(newest - self._k - 1, 0) % size]
            values = (1.0 - self._f) * a + self._f * b
        else:
            values = a.copy()
        values += self.bias
        if self.sigma.any():
            values += self.sigma * self.rng.standard_normal(3)
        q = self.step
        if q.any():
            values = np.where(q > 0, np.round(values / np.where(q > 0, q, 1.0)) * q, values)
        return values


def sensor_chain(cfg: Config, step: float | None = None) -> SensorChain | None:
    """The chain of ``cfg.plant.sensor``, or None when it is ideal (nothing to apply)."""
    if cfg.plant is None or not cfg.plant.sensor_keys:
        return None
    return SensorChain(cfg, step)
