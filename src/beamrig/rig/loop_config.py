"""The live loop's config: the offline config with ``time.dt`` set to one loop period.

The observer and the simulated plant step once per cycle, so in a live run
Δt = 1/rate in model units (:class:`beamrig.units.Scaling`), validated like any
config (for a ``sim.scheme: paper`` config the CFL bound then limits how slow the loop
may run; the energy scheme takes any period).
"""

from __future__ import annotations

from ..config import Config, replaced
from ..errors import ConfigError

__all__ = ["rig_config"]


#: keys the loop's rate sets, and what to do about an error in them
_FROM_THE_RATE = {"time.dt": "; raise the rate or coarsen grid.dx", "time.duration": ""}


def rig_config(cfg: Config, rate_hz: float | None = None) -> Config:
    """The config with ``time.dt`` set to one loop period in model units (and validated).

    The loop's parts take the result's ``scaling`` (one object per run; the rate and Δt
    do not change it: it depends on ``model.physical`` only).
    """
    rate = rate_hz or cfg.rig.rate_hz
    dt = cfg.scaling.time_from_si(1.0 / rate)
    try:
        # time.duration is derived (never None) once a config is validated
        return replaced(cfg, {"time.dt": dt, "time.duration": max(cfg.time.duration or 0.0, dt),
                              "rig.rate_hz": rate})
    except ConfigError as exc:
        if exc.key not in _FROM_THE_RATE:
            raise
        # the loop period is the rig's time step (time.dt; so many periods: time.duration's bound)
        raise ConfigError("rig.rate_hz", f"{rate:g} Hz gives a step of {dt:.6g} model time units; "
                                         f"{exc}{_FROM_THE_RATE[exc.key]}") from None
