"""The control laws, by ``control.law``: a registration table, not an if-chain.

Each entry builds the law for a validated config and the run's observer; the result
has ``state`` (the limiter's array of :mod:`beamrig.control`), ``flags``, ``last``,
``reset`` and ``set_gains``, and is called once per cycle after the observer step:

* ``passivity`` — :class:`beamrig.control.PassivityLaw`, U = −c0 ŵ(1) − c1 ŵ_t(1)
  (the paper's law; called with (ŵ(1), ŵ_t(1)));
* ``lqr`` — :class:`.lqr_step.LqrLaw`, U = −G x̂ on K modes and the base, G from one
  DARE at start-up (:mod:`.lqr_design`; called with no arguments: it reads the observer).

The fused per-cycle kernels of the live loop are in :mod:`beamrig.rig.control_step`.
"""

from __future__ import annotations

import math
from typing import Callable

from ..control import PassivityLaw

__all__ = ["LAWS", "make_law", "offline_command", "law_arrays"]


def _passivity(cfg, observer, slew_limit: float, dt: float) -> PassivityLaw:
    c = cfg.control
    return PassivityLaw(c.c0, c.c1, c.force_limit, slew_limit, dt)


def _lqr(cfg, observer, slew_limit: float, dt: float):
    from .lqr_design import design_from_config
    from .lqr_step import LqrLaw

    modes = observer.modes if observer.kind == "modal" else None
    return LqrLaw(design_from_config(cfg, modes), observer, cfg.control.force_limit, slew_limit, dt)


#: ``control.law`` → builder(cfg, observer, slew_limit, dt)
LAWS: dict[str, Callable] = {"passivity": _passivity, "lqr": _lqr}


def make_law(cfg, observer, slew_limit: float = math.inf, dt: float = 1.0):
    """The law ``cfg.control.law`` names, bound to ``observer`` (validated config)."""
    return LAWS[cfg.control.law](cfg, observer, slew_limit, dt)


def offline_command(law, observer) -> Callable[[], float]:
    """A no-argument callable: this step's command from ``observer``'s estimate."""
    if isinstance(law, PassivityLaw):
        return lambda: law(observer.base_position, observer.base_velocity)
    return law


def law_arrays(law) -> tuple:
    """The arrays a fused control kernel takes after the observer's (:mod:`beamrig.rig.control_step`):
    the passivity law's state, or the LQR's state, gain, estimate map and x̂."""
    if isinstance(law, PassivityLaw):
        return (law.state,)
    return law.fused_arrays
