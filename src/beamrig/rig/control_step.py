"""One control computation: SI measurements → observer → limited passivity law → SI command.

The live loop (:mod:`beamrig.rig.controller`) and offline replay
(:mod:`beamrig.log.replay`) both call :class:`ControlStep`, so a replay with the
logged config recomputes the logged commands bit for bit.  Units are converted
here through :class:`beamrig.units.Scaling` (the config's ``model.physical``).
"""

from __future__ import annotations

import math

import numpy as np

from ..config import Config
from ..control import PassivityLaw
from ..model.beam import initial_shape
from ..observer import Observer
from ..protocol import frames as F
from ..units import Scaling


class ControlStep:
    """Observer and law for a rig config (``time.dt`` = one loop period, see ``rig_config``).

    After each call the attributes ``u`` (model units), ``u_n`` (N), ``position``
    (ŵ(1)), ``velocity`` (ŵ_t(1)) and ``flags`` (law limits) hold this cycle's
    values; ``v_hat`` (V̂, which the law does not use) is refreshed every
    ``energy_every`` calls.
    """

    def __init__(self, cfg: Config, *, kernel_cache_dir=None, energy_every: int = 1) -> None:
        self.cfg = cfg
        self.scale = Scaling.from_config(cfg)
        x = np.linspace(0.0, 1.0, cfg.nodes)
        self.initial = cfg.observer.initial_scale * initial_shape(x, cfg.initial.shape_amplitude)
        self.observer = Observer.from_config(cfg, initial_shape=self.initial, cache_dir=kernel_cache_dir)
        c = cfg.control
        self.law = PassivityLaw(c.c0, c.c1, c.force_limit, cfg.rig.slew_limit, cfg.time.dt)
        self.u = self.u_n = self.position = self.velocity = self.v_hat = 0.0
        self.flags = 0
        self.energy_every = energy_every  #: V̂ is recomputed every this many calls
        self._calls = 0
        self._warm_up()

    def _warm_up(self) -> None:
        """JIT-compile the observer step and V̂ now, not in the first cycle."""
        self.observer.step(0.0, 0.0, 0.0)
        self.observer.step(0.0, 0.0, 0.0)
        _ = self.observer.energy
        self.reset()

    def reset(self) -> None:
        self.observer.reset(self.initial)
        self.law.reset()
        self._calls = 0

    def __call__(self, w0_m: float, phi0_rad: float, base_m: float, wt0_mps: float,
                 active: bool) -> float:
        """Step the observer with this cycle's measurements; return the command in newtons.

        ``wt0_mps`` is NaN unless the tip velocity is measured; ``active`` False
        (drive not enabled, or stopping) commands exactly 0 and resets the slew limit.
        """
        s = self.scale
        wt0 = s.velocity_from_si(wt0_mps) if wt0_mps == wt0_mps else math.nan
        obs = self.observer
        obs.step(s.length_from_si(w0_m), phi0_rad, s.length_from_si(base_m), wt0)
        self.position, self.velocity = obs.base_position, obs.base_velocity
        self._calls += 1
        if self._calls >= self.energy_every:
            self._calls = 0
            self.v_hat = obs.energy
        if active:
            self.u = self.law(self.position, self.velocity)
        else:
            self.u = 0.0
            self.law.reset()
        self.flags = self.law.flags
        u_n = s.force_to_si(self.u)
        if not -F.FORCE_LIMIT_N <= u_n <= F.FORCE_LIMIT_N:  # the wire range; config limits are tighter
            u_n = math.copysign(F.FORCE_LIMIT_N, u_n)
        self.u_n = u_n
        return u_n

    @property
    def finite(self) -> bool:
        return math.isfinite(self.position) and math.isfinite(self.velocity) and math.isfinite(self.v_hat)
