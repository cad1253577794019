"""The live loop's config: the offline config with ``time.dt`` set to one loop period.

The observer and the simulated plant step once per cycle, so in a live run
Δt = 1/rate in model units (:class:`beamrig.units.Scaling`), validated like any
config (for a ``sim.scheme: paper`` config the CFL bound then limits how slow the loop
may run; the energy scheme takes any period).
"""

from __future__ import annotations

from ..config import Config, replaced
from ..errors import ConfigError
from ..units import Scaling


def rig_config(cfg: Config, rate_hz: float | None = None) -> Config:
    """The config with ``time.dt`` set to one loop period in model units (and validated)."""
    rate = rate_hz or cfg.rig.rate_hz
    dt = Scaling.from_config(cfg).time_from_si(1.0 / rate)
    try:
        return replaced(cfg, {"time.dt": dt, "time.duration": max(cfg.time.duration, dt),
                              "rig.rate_hz": rate})
    except ConfigError as exc:
        if str(exc).startswith("time.dt"):  # the loop period is the rig's time step
            raise ConfigError(f"rig.rate_hz: {rate:g} Hz gives a step of {dt:.6g} model time units; "
                              f"{exc}; raise the rate or coarsen grid.dx") from None
        if str(exc).startswith("time.duration"):  # so many periods the history bound is hit
            raise ConfigError(f"rig.rate_hz: {rate:g} Hz gives a step of {dt:.6g} model time units; "
                              f"{exc}") from None
        raise
